"""The simulated Panda: IK within limits to 5 mm, gripper coupling, table guard, home pose out of view."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from adaptpnp.camera import deproject
from adaptpnp.contracts.common import ErrorCode
from adaptpnp.sim.render import render
from services.executor.arm import FINGERTIP_BELOW_TCP_M, MAX_APERTURE_M, MotionError, top_down_orientation
from tests.executor.executor_scenes import box_scene, world_and_arm


@pytest.fixture
def rig():
    world, arm = world_and_arm(box_scene(0))
    yield world, arm
    arm.close()
    world.close()


def test_ik_reaches_random_reachable_points_to_5mm(rig) -> None:
    _, arm = rig
    rng = np.random.default_rng(7)
    for _ in range(40):
        target = (rng.uniform(0.3, 0.7), rng.uniform(-0.35, 0.35), rng.uniform(0.03, 0.4))
        orn = top_down_orientation(rng.uniform(-math.pi, math.pi))
        q = arm.solve_ik(target, orn)
        assert np.all(q >= arm.lower - 1e-4) and np.all(q <= arm.upper + 1e-4), "IK left the joint limits"
        pos, _ = arm.fk(q)
        assert np.linalg.norm(pos - np.asarray(target)) < 0.005


def test_the_physical_arm_tracks_its_ik_solutions(rig) -> None:
    _, arm = rig
    rng = np.random.default_rng(3)
    for _ in range(4):
        target = np.array([rng.uniform(0.35, 0.65), rng.uniform(-0.3, 0.3), rng.uniform(0.15, 0.35)])
        arm.move_joints(arm.solve_ik(target, top_down_orientation(rng.uniform(-1.0, 1.0))))
        pos, _ = arm.tcp_pose()
        assert np.linalg.norm(pos - target) < 0.005


def test_straight_line_moves_stay_on_the_line(rig) -> None:
    _, arm = rig
    orn = top_down_orientation(0.3)
    arm.move_joints(arm.solve_ik((0.4, -0.2, 0.2), orn))
    end = np.array([0.55, 0.2, 0.2])
    result = arm.move_linear(end, orn, speed=0.2)
    assert result.tracking_error_m < 0.005
    assert abs(arm.tcp_pose()[0][2] - 0.2) < 0.005


def test_far_points_are_out_of_reach(rig) -> None:
    _, arm = rig
    with pytest.raises(MotionError) as err:
        arm.solve_ik((1.5, 0.0, 0.1), top_down_orientation(0.0))
    assert err.value.code is ErrorCode.out_of_reach


def test_fingertips_are_never_commanded_below_the_table(rig) -> None:
    _, arm = rig
    orn = top_down_orientation(0.0)
    arm.move_joints(arm.solve_ik((0.6, 0.3, 0.1), orn))
    with pytest.raises(MotionError) as err:
        arm.move_linear((0.6, 0.3, FINGERTIP_BELOW_TCP_M - 0.01), orn)
    assert err.value.code is ErrorCode.collision
    assert arm.tcp_pose()[0][2] > 0.09, "a rejected move must not move the arm"


def test_gear_coupled_fingers_open_to_8cm_and_close(rig) -> None:
    _, arm = rig
    assert arm.open_gripper() == pytest.approx(MAX_APERTURE_M, abs=0.003)
    assert arm.close_gripper() < 0.003
    arm.set_aperture(0.05)
    left, right = (s for s in arm.finger_positions())
    assert left == pytest.approx(right, abs=0.002), "the gear constraint keeps the fingers symmetric"
    assert left + right == pytest.approx(0.05, abs=0.003)


def test_home_pose_keeps_the_arm_out_of_the_cameras_view_of_the_table(rig) -> None:
    world, arm = rig
    camera = world.spec.camera
    _, depth, seg = render(world.client, camera, segmentation=True)
    assert seg is not None
    arm_pixels = np.argwhere((seg & ((1 << 24) - 1)) == arm.robot_id)
    # only the base (at the table's near edge) may show: every arm pixel is a point behind x = 0.15 m
    for v, u in arm_pixels[:: max(1, len(arm_pixels) // 200)]:
        point = deproject(float(u), float(v), float(depth[v, u]), camera)
        assert point[0] < 0.15, f"the arm occludes the table at {point}"
    box_pixels = int(np.sum((seg & ((1 << 24) - 1)) == world.body_id("box")))
    p.resetBasePositionAndOrientation(arm.robot_id, (0, 0, -5), (0, 0, 0, 1), physicsClientId=world.client)
    _, _, seg_without_arm = render(world.client, camera, segmentation=True)
    assert seg_without_arm is not None
    assert box_pixels > 300
    unoccluded = int(np.sum((seg_without_arm & ((1 << 24) - 1)) == world.body_id("box")))
    assert box_pixels == unoccluded, "the arm hides part of the box"
