"""The push skill adapts to the object: boxes of other proportions, masses and frictions, described with any body
axis up, are pushed to the Box task's targets within the request's thresholds (not a fixture's slack)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import ObjectSpec, SceneSpec
from adaptpnp.geometry import quat_from_axis_angle, quat_from_yaw, quat_multiply, yaw_of
from services.executor.skills import push
from services.executor.skills.base import orientation_error, position_error, signed_yaw_error, world_yaw_between
from services.executor.skills.push import push_tip_height, resting_axis, tilt
from tests.executor.executor_scenes import box_scene, world_and_arm

#: Body relabellings: the same box with its up axis along body z, y or x (size permuted to match).
RELABEL = {
    "z": ((0, 1, 2), (0.0, 0.0, 0.0, 1.0)),
    "y": ((0, 2, 1), quat_from_axis_angle((1.0, 0.0, 0.0), math.pi / 2)),  # body y up
    "x": ((2, 1, 0), quat_from_axis_angle((0.0, 1.0, 0.0), -math.pi / 2)),  # body x up
}


def generated_box(seed: int) -> tuple[SceneSpec, str]:
    """The Box scene of ``seed`` with a box of size, mass, friction and body labelling drawn from ``seed``."""
    rng = np.random.default_rng([seed, 0xB0C5])
    size = (float(rng.uniform(0.13, 0.24)), float(rng.uniform(0.09, 0.14)), float(rng.uniform(0.05, 0.12)))
    label = ("z", "y", "x")[seed % 3]
    order, relabel = RELABEL[label]
    spec = box_scene(seed)
    box = spec.objects[0]
    body_size = tuple(size[i] for i in order)
    # lying on its (drawn) bottom face at the scene's heading (the Box task also starts boxes on their sides)
    heading = quat_from_yaw(yaw_of(box.pose.orientation))
    start = Pose(position=(*box.pose.position[:2], size[2] / 2), orientation=quat_multiply(heading, relabel))
    assert spec.target.pose is not None
    goal_q = quat_multiply(spec.target.pose.orientation, relabel)
    goal = Pose(position=(*spec.target.pose.position[:2], size[2] / 2), orientation=goal_q)
    obj = box.model_copy(
        update={
            "size": body_size,
            "pose": start,
            "mass": float(rng.uniform(0.3, 1.5)),
            "friction": float(rng.uniform(0.35, 0.7)),
        }
    )
    target = spec.target.model_copy(update={"pose": goal})
    return spec.model_copy(update={"objects": [obj], "target": target}), label


def test_the_resting_axis_and_the_heading_come_from_the_world_not_the_labels() -> None:
    box = ObjectSpec(name="b", size=(0.2, 0.1, 0.11), mass=0.5, pose=Pose(position=(0.5, 0.0, 0.05)))
    for label, (_, relabel) in RELABEL.items():
        q = quat_multiply(quat_from_yaw(0.4), relabel)
        axis = resting_axis(box, Pose(position=(0.5, 0.0, 0.05), orientation=q))
        assert axis[" xyz".index(label) - 1] == 1.0, label
        assert tilt(Pose(position=(0.5, 0.0, 0.05), orientation=q), axis) == pytest.approx(0.0, abs=1e-9)
        turned = quat_multiply(quat_from_yaw(0.4 + 0.3), relabel)
        assert world_yaw_between(q, turned) == pytest.approx(0.3, abs=1e-9), label
        a = Pose(position=(0.5, 0.0, 0.05), orientation=q)
        b = Pose(position=(0.5, 0.0, 0.05), orientation=turned)
        assert signed_yaw_error(box, a, b) == pytest.approx(0.3, abs=1e-9), label
    # a card leaning 60 degrees on a wall rests on its large face: its thin axis, not the long one nearer vertical
    card = ObjectSpec(name="c", size=(0.12, 0.08, 0.015), mass=0.05, pose=Pose(position=(0.5, 0.0, 0.05)))
    lean = Pose(position=(0.5, 0.0, 0.05), orientation=quat_from_axis_angle((0.0, 1.0, 0.0), math.radians(60)))
    assert resting_axis(card, lean)[2] == 1.0
    assert math.degrees(tilt(lean, resting_axis(card, lean))) == pytest.approx(60.0)


def test_the_contact_height_keeps_the_hand_over_tall_objects_and_the_fingertips_on_thin_ones() -> None:
    from services.executor.arm import HAND_ABOVE_FINGERTIP_M, TABLE_CLEARANCE_M

    for h in (0.09, 0.10, 0.12, 0.2):
        tip = push_tip_height(h)
        assert tip + HAND_ABOVE_FINGERTIP_M >= h + 0.004 - 1e-12, h  # the overhanging hand clears the top
        assert tip < h - 0.03, h  # at least 3 cm of the face meets the fingertips
    for h in (0.005, 0.01, 0.012):
        tip = push_tip_height(h)
        assert TABLE_CLEARANCE_M < tip <= max(h / 2, TABLE_CLEARANCE_M + 0.0005) + 1e-12, h
    assert push_tip_height(0.015) == pytest.approx(0.0075)


@pytest.mark.parametrize("seed", range(6))
def test_generated_boxes_are_pushed_within_the_requests_thresholds(seed: int) -> None:
    spec, label = generated_box(seed)
    obj = spec.objects[0]
    assert spec.target.pose is not None
    world, arm = world_and_arm(spec, seed)
    try:
        result = push(world, arm, obj.name, spec.target.pose, seed=seed)
        pose = world.get_pose(obj.name)
        d = position_error(pose, spec.target.pose, planar=True)
        e = math.degrees(orientation_error(obj, pose, spec.target.pose))
        print(f"seed {seed}: {obj.size} up={label} mass {obj.mass:.2f} mu {obj.friction:.2f}: {d * 100:.1f} cm {e:.1f}")
        assert result.success, result.message
        # the request's 1.5 cm and 5 degrees, measured here (no fixture slack: the box lies flat)
        assert d <= 0.015 + 1e-9 and e <= 5.0 + 1e-9, (d, e)
    finally:
        arm.close()
        world.close()
