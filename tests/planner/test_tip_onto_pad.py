"""Tipping before a placement on a pad (issue 12): a box lying too wide to grasp whose target stands it on a
narrower face on a raised pad is tipped over on the table first, then carried onto the pad."""

from __future__ import annotations

import math

import numpy as np
import pytest
from planner_factories import box_description, failed, plan_request

from adaptpnp.contracts import ErrorCode, ObjectDescription, PlanSkeleton, Pose
from adaptpnp.geometry import quat_from_axis_angle, quat_from_yaw, quat_multiply
from services.planner.offline import reach
from services.planner.offline.backend import OfflineBackend
from services.planner.offline.scene_facts import Scene
from services.planner.offline.strategies import STRATEGIES

backend = OfflineBackend()
PAD_TOP = 0.02


def labels(plan: PlanSkeleton) -> list[str]:
    return [s.label() for s in plan.steps]


def pad_scene(seed: int, size: tuple[float, float, float] | None = None):  # type: ignore[no-untyped-def]
    """A box lying flat (wider than the gripper both ways), a 2 cm pad, and a target standing the box on its
    long, thin side on the pad (body y up, so it is its z extent across there); sizes and places seeded."""
    rng = np.random.default_rng([seed, 3])
    if size is None:
        size = (float(rng.uniform(0.14, 0.2)), float(rng.uniform(0.09, 0.13)), float(rng.uniform(0.04, 0.065)))
    d = box_description()
    box_xy = (float(rng.uniform(0.35, 0.55)), float(rng.uniform(0.0, 0.25)))
    pad_xy = (float(rng.uniform(0.45, 0.6)), float(rng.uniform(-0.35, -0.15)))
    bodies = [
        b.model_copy(update={"size_m": size, "position": (*box_xy, size[2] / 2), "upright": True})
        if b.name == "box"
        else b
        for b in d.bodies
    ]
    pad = ObjectDescription(
        name="pad", role="fixture", shape="box", size_m=(0.25, 0.2, PAD_TOP), position=(*pad_xy, PAD_TOP / 2),
        yaw_deg=0.0, upright=True,
    )  # fmt: skip
    tilt = quat_multiply(
        quat_from_yaw(float(rng.uniform(-0.5, 0.5))), quat_from_axis_angle((1.0, 0.0, 0.0), math.pi / 2)
    )
    target = Pose(position=(*pad_xy, PAD_TOP + size[1] / 2), orientation=tilt)
    return d.model_copy(update={"bodies": [*bodies, pad], "target_pose": target})


@pytest.mark.parametrize("seed", range(6))
def test_a_box_too_wide_to_grasp_is_tipped_then_carried_onto_its_pad(seed: int) -> None:
    d = pad_scene(seed)
    s = Scene.of(d)
    assert s.target_support() is not None and s.needs_tip_onto_pad()
    first = backend.plan(plan_request(description=d)).plan
    assert labels(first)[0] == "grasp(box)"
    replan = backend.plan(plan_request([failed(first, 0, ErrorCode.no_grasp_found)], d)).plan
    assert labels(replan) == [
        "rotate(box, place=toward target)",
        "grasp(box)",
        "moveto(box, place=target)",
        "release()",
    ]
    assert "onto the pad" in replan.reasoning


def test_no_tip_onto_a_pad_for_a_thin_card_one_already_graspable_or_one_that_stays_too_wide() -> None:
    thin = Scene.of(pad_scene(0, (0.15, 0.10, 0.012)))  # a card: raised against a fixture or an edge instead
    assert not thin.needs_tip_onto_pad() and STRATEGIES["tip_then_place_on_pad"].build(thin) is None
    narrow = Scene.of(pad_scene(0, (0.15, 0.06, 0.05)))  # graspable as it lies: no tip needed
    assert not narrow.needs_tip_onto_pad()
    wide = Scene.of(pad_scene(0, (0.15, 0.12, 0.09)))  # on the target's face still 9 cm across
    assert not wide.needs_tip_onto_pad()


def test_the_tip_is_refused_where_no_staging_point_is_in_reach() -> None:
    d = pad_scene(1)
    far = [
        b.model_copy(update={"position": (1.25, 0.5, b.position[2])}) if b.name in ("box", "pad") else b
        for b in d.bodies
    ]
    assert d.target_pose is not None
    target = d.target_pose.model_copy(update={"position": (1.25, 0.5, d.target_pose.position[2])})
    s = Scene.of(d.model_copy(update={"bodies": far, "target_pose": target}))
    assert s.needs_tip_onto_pad() and not reach.within_reach(s.d, 1.25, 0.5)
    assert STRATEGIES["tip_then_place_on_pad"].build(s) is None
