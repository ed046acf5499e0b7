"""Grasp approaches that adapt (issue 12): a straight approach that meets a joint limit or a singularity gives way
to the wrist turned half a turn (the fingers swapped), then to the next grasp, before the grasp fails."""

from __future__ import annotations

import dataclasses
import importlib
import math

import numpy as np
import pytest

from adaptpnp.contracts.common import ErrorCode
from adaptpnp.geometry import quat_angle, quat_to_matrix, yaw_of
from adaptpnp.grasping import Grasp, GraspConfig, GraspResult, hand_orientation
from services.executor.arm import MotionError
from tests.executor.executor_scenes import narrow_box_scene, world_and_arm

grasp_module = importlib.import_module("services.executor.skills.grasp")  # the package exports the function


def top_down_grasp(world, turn_deg: float = 0.0) -> Grasp:  # type: ignore[no-untyped-def]
    """A top-down grasp of the narrow box across its 5 cm (its body y axis), the closing axis turned ``turn_deg``."""
    pose = world.get_pose("box")
    yaw = yaw_of(pose.orientation) + math.pi / 2 + math.radians(turn_deg)
    orn = hand_orientation(np.array([0.0, 0.0, -1.0]), np.array([math.cos(yaw), math.sin(yaw), 0.0]))
    return Grasp(
        position=(pose.position[0], pose.position[1], pose.position[2] + 0.01),
        orientation=orn,
        width=0.05,
        approach=(0.0, 0.0, -1.0),
        kind="top-down",
        com_distance=0.0,
        clearance=0.02,
        ik_cost=0.0,
        joints=(),
        contacts=((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
    )


def test_wrist_turns_are_the_same_grasp_with_the_fingers_swapped() -> None:
    orn = hand_orientation(np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0]))
    same, turned = grasp_module.wrist_turns(orn)
    a, b = quat_to_matrix(same), quat_to_matrix(turned)
    assert np.allclose(a[:, 2], b[:, 2])  # the same approach
    assert np.allclose(a[:, 1], -b[:, 1])  # the closing axis reversed: the same pair of contacts


def test_a_grasp_without_ik_as_planned_is_taken_with_the_wrist_turned(monkeypatch) -> None:
    """The arm's IK is made to refuse the grasp's orientation as planned (what a wall turned 60 degrees did to the
    issue's grasp): the skill takes the same grasp with the fingers swapped instead of failing."""
    world, arm = world_and_arm(narrow_box_scene(0))
    try:
        g = top_down_grasp(world)
        solve = arm.solve_ik

        def refusing(pos, orn, **kw):  # type: ignore[no-untyped-def]
            if quat_angle(orn, g.orientation) < math.radians(5.0):
                raise MotionError(ErrorCode.ik_failure, "no joint solution (refused by the test)")
            return solve(pos, orn, **kw)

        monkeypatch.setattr(arm, "solve_ik", refusing)
        cfg = GraspConfig()
        opening = g.width + 2 * cfg.clearance_m + 0.004
        approach = grasp_module.plan_approach(world, arm, g, cfg, opening)
        assert approach.turned
        monkeypatch.setattr(grasp_module, "plan_for", lambda *a, **k: GraspResult([g], counts={"ik_feasible": 1}))
        result = grasp_module.grasp(world, arm, "box")
        assert result.success, result.message
        assert any("wrist turned half a turn" in line for line in result.log), result.log
        _, orn = arm.tcp_pose()
        closing_now = quat_to_matrix(orn)[:, 1]
        assert float(closing_now @ quat_to_matrix(g.orientation)[:, 1]) < -0.9  # the fingers swapped
        # without the turn the same grasp fails: the planner's IK filter alone (as planned) refuses it
        with pytest.raises(MotionError):
            refusing(g.position, g.orientation)
    finally:
        arm.close()
        world.close()


def test_when_neither_turn_approaches_the_next_grasp_is_taken(monkeypatch) -> None:
    world, arm = world_and_arm(narrow_box_scene(0))
    try:
        good = top_down_grasp(world, 180.0)
        # an unreachable grasp first: far beyond the arm (both turns fail), then a good one
        bad = dataclasses.replace(good, position=(1.5, 0.0, good.position[2]))
        rigged = GraspResult([bad, good], counts={"ik_feasible": 2})
        monkeypatch.setattr(grasp_module, "plan_for", lambda *a, **k: rigged)
        result = grasp_module.grasp(world, arm, "box")
        assert result.success, result.message
        assert result.actions == 2
        assert any("cannot reach the pre-grasp pose" in line for line in result.log)
    finally:
        arm.close()
        world.close()


def test_the_planners_filter_keeps_only_grasps_whose_approach_works() -> None:
    """Every grasp the planner returns has a straight approach in one of its two wrist turns."""
    world, arm = world_and_arm(narrow_box_scene(3), 3)
    try:
        cfg = GraspConfig()
        planned = grasp_module.plan_for(world, arm, "box", config=cfg, seed=0)
        assert planned.found
        for g in planned.grasps:
            opening = min(g.width + 2 * cfg.clearance_m + 0.004, 0.08)
            grasp_module.plan_approach(world, arm, g, cfg, opening)  # raises if neither turn approaches
    finally:
        arm.close()
        world.close()


def test_a_carry_with_no_way_down_descends_from_another_place_pose(monkeypatch) -> None:
    """The first place pose's descent is made to fail (as the straight line into a joint limit did on Slot seed 2000):
    the carry goes back to another symmetric equivalent's pre-place pose and sets the box down from there."""
    from adaptpnp.contracts.common import Pose
    from adaptpnp.geometry import quat_from_yaw
    from services.executor.skills import moveto as carry
    from services.executor.skills.base import orientation_error

    moveto_module = importlib.import_module("services.executor.skills.moveto")
    world, arm = world_and_arm(narrow_box_scene(0))
    try:
        held = grasp_module.grasp(world, arm, "box")
        assert held.success, held.message
        real = moveto_module._descend
        calls = {"n": 0}

        def first_fails(a, place, log):  # type: ignore[no-untyped-def]
            calls["n"] += 1
            if calls["n"] == 1:
                raise MotionError(ErrorCode.ik_failure, "no way down (made to fail by the test)")
            return real(a, place, log)

        monkeypatch.setattr(moveto_module, "_descend", first_fails)
        goal = Pose(position=(0.45, 0.15, 0.03), orientation=quat_from_yaw(0.5))
        result = carry(world, arm, "box", goal)
        assert result.success, result.message
        assert calls["n"] >= 2 and any("another place pose" in line for line in result.log), result.log
        pose = world.get_pose("box")
        assert np.linalg.norm(np.asarray(pose.position[:2]) - goal.position[:2]) < 0.015
        assert math.degrees(orientation_error(world.object_spec("box"), pose, goal)) < 5.0
    finally:
        arm.close()
        world.close()
