"""Grasp, moveto and release: the Box is too wide, a narrow box is grasped, carried and put down."""

from __future__ import annotations

import math

import numpy as np
import pytest
from executor_scenes import box_scene, narrow_box_scene, world_and_arm

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.geometry import quat_from_yaw
from services.executor.skills import grasp, moveto, release
from services.executor.skills.base import orientation_error


@pytest.mark.parametrize("seed", range(5))
def test_the_box_is_too_wide_to_grasp(seed: int) -> None:
    spec = box_scene(seed)
    world, arm = world_and_arm(spec)
    try:
        before = world.get_pose("box")
        result = grasp(world, arm, "box")
        assert not result.success and result.code is ErrorCode.no_grasp_found
        # the planner names its narrowest antipodal width (the box's smallest extent) and the aperture
        narrowest = min(spec.objects[0].size)
        assert f"{narrowest * 100:.1f} cm across" in result.message and "8.0 cm" in result.message
        assert world.get_pose("box").position == pytest.approx(before.position, abs=1e-4), "nothing may move"
    finally:
        arm.close()
        world.close()


@pytest.mark.parametrize("seed", [0, 3])
def test_a_narrow_box_is_grasped_carried_and_released(seed: int) -> None:
    spec = narrow_box_scene(seed)
    world, arm = world_and_arm(spec, seed)
    try:
        z0 = world.get_pose("box").position[2]
        result = grasp(world, arm, "box")
        assert result.success, result.message
        assert world.get_pose("box").position[2] - z0 > 0.03, "the box rose with the hand"
        assert all(arm.finger_contacts("box"))
        goal = Pose(position=(0.45, 0.15, 0.03), orientation=quat_from_yaw(0.5))
        moved = moveto(world, arm, "box", goal)
        assert moved.success, moved.message
        assert all(arm.finger_contacts("box")), "moveto keeps the grasp"
        released = release(world, arm)
        assert released.success and arm.holding is None
        pose = world.get_pose("box")
        assert np.linalg.norm(np.asarray(pose.position) - goal.position) < 0.015
        assert math.degrees(orientation_error(spec.objects[0], pose, goal)) < 5.0
        assert not any(arm.finger_contacts("box"))
    finally:
        arm.close()
        world.close()


def test_moveto_without_a_grasp_reports_not_grasped() -> None:
    world, arm = world_and_arm(narrow_box_scene(1))
    try:
        result = moveto(world, arm, "box", Pose(position=(0.4, 0.1, 0.03)))
        assert not result.success and result.code is ErrorCode.not_grasped
    finally:
        arm.close()
        world.close()
