"""The offline selector: the candidate nearest the target (on the target's face for a tip), else the best-ranked."""

from __future__ import annotations

import math

import pytest
from planner_factories import TARGET_POSITION, TARGET_YAW, box_description, png_image

from adaptpnp.contracts import CandidateView, ErrorCode, PlanStep, Pose, Primitive, SelectRequest
from adaptpnp.geometry import quat_from_axis_angle, quat_from_yaw, quat_multiply
from services.planner.base import PlannerError
from services.planner.offline.backend import OfflineBackend

backend = OfflineBackend()


def candidates() -> list[CandidateView]:
    tx, ty, tz = TARGET_POSITION
    return [
        CandidateView(
            index=0, pose=Pose(position=(tx + 0.06, ty, tz), orientation=quat_from_yaw(TARGET_YAW)), image=png_image()
        ),
        # right place, but 180 deg off: the same box footprint, so the yaw error is zero (symmetry-blind)
        CandidateView(
            index=1, pose=Pose(position=(tx + 0.01, ty, tz), orientation=quat_from_yaw(TARGET_YAW + math.pi))
        ),
        CandidateView(
            index=2, pose=Pose(position=(tx, ty, tz), orientation=quat_from_yaw(TARGET_YAW + math.radians(40)))
        ),
        CandidateView(index=3, pose=Pose(position=(0.3, 0.3, tz))),
    ]


def select(step: PlanStep, cands: list[CandidateView] | None = None, region: bool = False):  # type: ignore[no-untyped-def]
    return backend.select(
        SelectRequest(
            instruction="Move the box to the target pose.",
            step=step,
            candidates=cands or candidates(),
            description=box_description(region=region),
        )
    )


def test_selection_picks_the_candidate_nearest_the_target_pose() -> None:
    answer = select(PlanStep(primitive=Primitive.push, object="box", params={"place": "target"}))
    # 1 cm and 0 deg (symmetric) beats 0 cm and 40 deg (40 deg ~ 12 cm at 3 cm per 10 deg) and 6 cm
    assert answer.index == 1
    assert "candidate 1" in answer.reasoning


def test_selection_without_a_target_place_takes_the_best_ranked() -> None:
    step = PlanStep(primitive=Primitive.push, object="box", params={"place": "nearest table edge"})
    assert select(step).index == 0
    shuffled = list(reversed(candidates()))
    assert select(step, shuffled).index == 0


def test_selection_for_a_region_target_takes_the_nearest_to_its_centre() -> None:
    answer = select(PlanStep(primitive=Primitive.moveto, object="box", params={"place": "target"}), region=True)
    assert answer.index == 2


def test_selection_returns_a_number_that_was_offered() -> None:
    cands = [c.model_copy(update={"index": c.index + 5}) for c in candidates()]
    for place in ("target", "nearest table edge"):
        answer = select(PlanStep(primitive=Primitive.push, object="box", params={"place": place}), cands)
        assert answer.index in {c.index for c in cands}


def test_selection_rejects_repeated_candidate_numbers() -> None:
    cands = [c.model_copy(update={"index": 0}) for c in candidates()]
    with pytest.raises(PlannerError) as info:
        select(PlanStep(primitive=Primitive.push, object="box", params={"place": "target"}), cands)
    assert info.value.code is ErrorCode.invalid_request


def test_selection_for_a_rotate_step_prefers_the_target_face() -> None:
    from adaptpnp.geometry import quat_from_axis_angle, quat_multiply

    tx, ty, tz = TARGET_POSITION
    target_q = quat_from_yaw(TARGET_YAW)
    on_side = quat_multiply(target_q, quat_from_axis_angle((1.0, 0.0, 0.0), math.pi / 2))  # another face down
    upside_down = quat_multiply(target_q, quat_from_axis_angle((1.0, 0.0, 0.0), math.pi))  # the same face, by symmetry
    cands = [
        CandidateView(index=0, pose=Pose(position=(tx, ty, tz), orientation=on_side)),  # exactly there, wrong face
        CandidateView(index=1, pose=Pose(position=(tx + 0.03, ty, tz), orientation=upside_down)),
        CandidateView(index=2, pose=Pose(position=(tx + 0.01, ty, tz), orientation=quat_from_yaw(TARGET_YAW + 0.3))),
    ]
    answer = select(PlanStep(primitive=Primitive.rotate, object="box", params={"place": "target"}), cands)
    # both 1 and 2 rest on the target's face; 2 is 1 cm and 17 deg off (score ~6 cm), 1 is 3 cm and 0 deg
    assert answer.index == 1
    assert "2 of 3 candidates rest on the target pose's face" in answer.reasoning
    # a push step compares headings only: the wrong-face candidate at the exact spot wins there
    assert select(PlanStep(primitive=Primitive.push, object="box", params={"place": "target"}), cands).index == 0


def test_selection_reads_the_heading_of_an_object_standing_on_its_end() -> None:
    """A target with the body x axis vertical (a mesh on its side, say): a candidate at the target, settled 2 degrees
    tilted, is nearest; its x axis's projected heading swings 90 degrees with that tilt, and scored by it (yaw_of)
    the selector took a candidate 1.9 cm off instead (the bunny on its side placed 1.4-1.9 cm off)."""
    up_x = quat_from_axis_angle((0.0, 1.0, 0.0), -math.pi / 2)  # body x along world z
    target = Pose(position=TARGET_POSITION, orientation=quat_multiply(quat_from_yaw(TARGET_YAW), up_x))
    tilted = quat_multiply(quat_from_axis_angle((1.0, 0.0, 0.0), math.radians(2.0)), target.orientation)
    d = box_description()
    bodies = [b.model_copy(update={"shape": "mesh"}) if b.name == "box" else b for b in d.bodies]
    d = d.model_copy(update={"bodies": bodies, "target_pose": target})
    x, y, z = TARGET_POSITION
    cands = [
        CandidateView(index=0, pose=Pose(position=(x + 0.019, y, z), orientation=target.orientation)),
        CandidateView(index=1, pose=Pose(position=TARGET_POSITION, orientation=tilted)),
    ]
    step = PlanStep(primitive=Primitive.moveto, object="box", params={"place": "target"})
    answer = backend.select(SelectRequest(instruction="Place it.", step=step, candidates=cands, description=d))
    assert answer.index == 1, answer.reasoning
