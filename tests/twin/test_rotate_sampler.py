"""Rotate sampling offers stand-up candidates where the pivot over an adjacent low stop puts the object."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptpnp.benchmarks import get
from adaptpnp.contracts import PlanStep, Pose
from adaptpnp.contracts.scene import FixtureSpec, SceneSpec
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import quat_from_yaw, quat_to_matrix
from adaptpnp.pivot import find_stop, stood_up_center
from services.twin.candidates import resting_offset
from services.twin.generators import generate
from services.twin.pipeline import evaluate_all
from services.twin.rotate_sampler import edge_rotations, order_faces, stand_up_landings


def _scene(seed: int, with_step: bool = True) -> tuple[SceneSpec, np.ndarray]:
    """A lying Box with a 1 cm step 15 cm deep, 2 cm beyond its face along its 18 cm axis (+x body)."""
    spec = get("box").make_scene(seed)
    box = spec.objects[0]
    u = quat_to_matrix(box.pose.orientation)[:2, 0]
    c = np.asarray(box.pose.position[:2]) + u * (box.size[0] / 2 + 0.02 + 0.075)
    step = FixtureSpec(
        name="step",
        size=(0.15, 0.3, 0.01),
        pose=Pose(position=(float(c[0]), float(c[1]), 0.005), orientation=quat_from_yaw(math.atan2(u[1], u[0]))),
    )
    return spec.model_copy(update={"fixtures": [step] if with_step else []}), u


def _request(spec: SceneSpec, n: int = 16) -> SampleRequest:
    assert spec.target.pose is not None
    return SampleRequest(
        scene=spec,
        step=PlanStep(primitive="rotate", object="box", params={"place": "target"}),
        anchor=spec.target.pose.position,
        n_candidates=n,
        chunk_size=8,
        render=False,
        seed=3,
    )


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_face_toward_an_adjacent_stop_lands_beyond_it_and_is_the_only_one_sampled(seed: int) -> None:
    spec, u = _scene(seed)
    box = spec.objects[0]
    faces = edge_rotations(box.pose.orientation)
    landings = stand_up_landings(spec, box, box.pose, faces)
    assert len(landings) == 1, "only the face whose tip moves the top toward the step"
    (i,) = landings
    top_moves = quat_to_matrix(faces[i])[:2, 2]  # the lying box's body z (up now) after the tip
    assert top_moves @ u == pytest.approx(1.0, abs=1e-9)
    stop = find_stop(spec, box, box.pose, u, max_height=box.size[2] / 3)
    assert stop is not None and stop.gap == pytest.approx(0.02, abs=1e-9)
    with_step = generate(_request(spec), range(16))
    bare = _scene(seed, with_step=False)[0]
    without = generate(_request(bare), range(16))
    ordered = order_faces(spec, box, box.pose, faces)
    assert ordered == [faces[i]], "only the face the stop lets the skill stand it up onto"
    assert order_faces(bare, box, box.pose, faces) == faces, "none reachable without the step: all, as before"
    assert [b.orientation for b in without[:4]] == pytest.approx(faces, abs=1e-12)
    for a in with_step:
        x, y = stood_up_center(box, box.pose, u, stop)
        assert a.position[2] == pytest.approx(0.01 + resting_offset(box, a.orientation), abs=1e-9), "on the step"
        if a.sample_id < len(ordered):
            assert a.position[:2] == pytest.approx((x, y), abs=1e-9)
            assert a.orientation == pytest.approx(faces[i], abs=1e-12)
        else:
            assert math.dist(a.position[:2], (x, y)) <= 0.01 + 1e-9


def test_stand_up_candidates_on_the_step_settle_feasibly() -> None:
    spec, _ = _scene(0)
    req = _request(spec, n=16)
    faces = edge_rotations(spec.objects[0].pose.orientation)
    (i,) = stand_up_landings(spec, spec.objects[0], spec.objects[0].pose, faces)
    evaluation = evaluate_all(req)
    landed = [o for o in evaluation.outcomes if o.sample_id % len(faces) == i]
    assert landed and all(o.feasible for o in landed), [o.reason for o in landed if not o.feasible]


@pytest.mark.parametrize("seed", range(10))
def test_a_rotate_toward_a_target_on_a_pad_samples_the_targets_face_first(seed: int) -> None:
    """Tip-pad scenes: a box lying too wide to grasp beside a low pad, its target standing it on its long side on the
    pad. Of the four faces it could be tipped onto, candidate 0 is the target's, the one the pad lets it stand up
    onto (before, some seeds' candidate 0 stood it on its 14-17 cm end, which the skill refuses)."""
    from adaptpnp_cli.pad_scenes import pad_scene

    spec = SceneSpec.model_validate(pad_scene(seed)["scene"]["spec"])
    box = spec.objects[0]
    assert spec.target.pose is not None
    req = SampleRequest(
        scene=spec,
        step=PlanStep(primitive="rotate", object="box", params={"place": "toward target"}),
        anchor=spec.target.pose.position,
        n_candidates=8,
        chunk_size=8,
        render=False,
        seed=seed,
    )
    first = generate(req, range(8))[0]
    down_target = -quat_to_matrix(spec.target.pose.orientation)[2, :]  # world down in the body frame
    down_first = -quat_to_matrix(first.orientation)[2, :]
    assert abs(float(down_first @ down_target)) > math.cos(math.radians(15.0))  # the same face (or its opposite twin)
    assert first.position[2] == pytest.approx(spec.fixtures[0].size[2] + box.size[1] / 2, abs=1e-6)  # on the pad
