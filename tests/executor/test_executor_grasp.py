"""Grasp, moveto and release: the Box is too wide, a narrow box is grasped, carried and put down."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.geometry import quat_from_yaw
from services.executor.arm import MotionError
from services.executor.skills import grasp, moveto, release
from services.executor.skills.base import orientation_error
from tests.executor.executor_scenes import box_scene, narrow_box_scene, world_and_arm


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


def test_a_grasp_whose_fingertips_would_pass_under_the_arms_table_clearance_is_skipped(monkeypatch) -> None:
    """The planner's proxy clears the table by its 2 mm margin; the arm refuses fingertips under 3 mm. A grasp
    between the two is not taken to the table (where the descent would fail): the next grasp is tried."""
    import dataclasses
    import importlib

    grasp_module = importlib.import_module("services.executor.skills.grasp")  # the package exports the function

    spec = narrow_box_scene(0)
    world, arm = world_and_arm(spec)
    try:
        planned = grasp_module.plan_for(world, arm, "box", config=grasp_module.GraspConfig(), seed=0)
        good = planned.grasps[0]
        tip = arm.lowest_fingertip_over_table(good.position, good.orientation)
        # the same grasp lowered so its fingertips pass 2 mm over the table
        drop = tip - (world.spec.table.height + 0.002)
        low = dataclasses.replace(good, position=(good.position[0], good.position[1], good.position[2] - drop))
        with pytest.raises(MotionError, match="3 mm clearance"):
            arm.check_height(low.position, low.orientation)
        rigged = dataclasses.replace(planned, grasps=[low, *planned.grasps])
        monkeypatch.setattr(grasp_module, "plan_for", lambda *a, **k: rigged)
        result = grasp(world, arm, "box")
        assert result.success, result.message
        assert any("3 mm clearance" in line for line in result.log), result.log
        assert result.actions == 2  # the second grasp (the first was skipped before its descent)
    finally:
        arm.close()
        world.close()
