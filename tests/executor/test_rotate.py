"""The rotate skill: edge choice, failure modes, and tipping a standing box onto its face."""

from __future__ import annotations

import math

import numpy as np
import pytest
from executor_scenes import world_and_arm

from adaptpnp.benchmarks import box as box_task
from adaptpnp.benchmarks import get
from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.scene import FixtureSpec, ObjectSpec
from adaptpnp.geometry import quat_from_axis_angle, quat_from_yaw, quat_multiply
from services.executor.skills import run_step
from services.executor.skills.base import lowest_point_z
from services.executor.skills.rotate import face_error, tip_plans

BOX = ObjectSpec(name="box", size=(0.18, 0.12, 0.09), mass=0.6, friction=1.0, pose=Pose(position=(0.5, 0.0, 0.09)))
LYING = quat_from_yaw(0.0)


def standing(yaw: float = 0.0) -> tuple[float, float, float, float]:
    return box_task.standing_orientation(yaw)


def test_face_error_ignores_heading_and_the_boxs_symmetries() -> None:
    assert face_error(BOX, quat_from_yaw(1.0), LYING) == pytest.approx(0.0, abs=1e-9)
    flipped = quat_multiply(quat_from_axis_angle((1, 0, 0), math.pi), LYING)  # upside down: same face class
    assert face_error(BOX, flipped, LYING) == pytest.approx(0.0, abs=1e-6)
    assert math.degrees(face_error(BOX, standing(), LYING)) == pytest.approx(90.0, abs=1e-6)


def test_the_support_edge_nearest_the_sub_goal_is_chosen() -> None:
    pose = Pose(position=(0.5, 0.0, 0.09), orientation=standing(0.0))  # the 9 cm axis along world y
    for side in (1.0, -1.0):
        goal = Pose(position=(0.5, 0.3 * side, 0.045), orientation=quat_from_yaw(0.4))
        plans = tip_plans(BOX, pose, goal, math.radians(15))
        assert len(plans) == 2, "a symmetric box tips onto its lying face either way along its 9 cm axis"
        best = plans[0]
        assert np.allclose(best.direction, (0.0, side), atol=1e-9)
        assert best.edge_distance < plans[1].edge_distance
        assert best.push_point[1] == pytest.approx(-side * 0.045)  # push on the opposite side
        assert math.degrees(best.balance_angle) == pytest.approx(math.degrees(math.atan2(0.045, 0.09)))
        assert not best.stands_up
    # the other neighbouring face (9 x 18 cm, 12 cm tall) is reached along the 12 cm axis
    side_face = quat_from_axis_angle((1, 0, 0), math.pi / 2)  # body y up
    plans = tip_plans(BOX, pose, Pose(position=(0.8, 0.0, 0.06), orientation=side_face), math.radians(15))
    assert plans and all(abs(p.direction[0]) == pytest.approx(1.0) for p in plans)


def _rotate_request(subgoal: Pose):  # type: ignore[no-untyped-def]
    from adaptpnp.contracts.execution import StepRequest
    from adaptpnp.contracts.plan import PlanStep, Primitive

    return StepRequest(
        step_id="r",
        step=PlanStep(primitive=Primitive.rotate, object="box", params={"place": "target"}),
        subgoal=subgoal,
    )


def test_standing_up_and_non_adjacent_faces_fail_before_anything_moves() -> None:
    spec = get("box").make_scene(0)  # lying
    world, arm = world_and_arm(spec)
    try:
        before = world.get_pose("box")
        up = Pose(position=(0.5, 0.0, 0.09), orientation=standing(0.0))
        result = run_step(world, arm, _rotate_request(up))
        assert not result.success and result.code is ErrorCode.invalid_plan
        assert "stand" in result.message and "support" in result.message
        same = run_step(world, arm, _rotate_request(spec.target.pose))
        assert same.success and same.actions == 0, "already on the sub-goal's face: nothing to do"
        assert math.dist(world.get_pose("box").position, before.position) < 1e-3
    finally:
        arm.close()
        world.close()


@pytest.mark.parametrize("seed", [5, 16, 27])
def test_rotate_tips_a_standing_box_onto_its_lying_face(seed: int) -> None:
    spec = get("box").make_scene(seed)
    assert box_task.is_standing(seed)
    world, arm = world_and_arm(spec, seed)
    try:
        start = world.get_pose("box")
        target = spec.target.pose
        result = run_step(world, arm, _rotate_request(target), seed=seed)
        pose = world.get_pose("box")
        assert result.success, result.message + "\n" + "\n".join(result.log)
        assert math.degrees(face_error(spec.objects[0], pose.orientation, target.orientation)) < 5.0
        assert lowest_point_z(spec.objects[0], pose) == pytest.approx(0.0, abs=0.003), "resting on the table"
        assert pose.position[2] == pytest.approx(0.045, abs=0.003)
        # it tipped toward the target: the centre moved closer to it
        d0 = math.dist(start.position[:2], target.position[:2])
        assert math.dist(pose.position[:2], target.position[:2]) < d0 - 0.05
        assert result.actions >= 1 and any("tipped" in line for line in result.log)
    finally:
        arm.close()
        world.close()


def test_a_wall_on_the_tipping_side_stalls_the_rotation() -> None:
    spec = get("box").make_scene(5)
    box = spec.objects[0]
    pose = Pose(position=(0.45, -0.05, 0.09), orientation=standing(0.0))  # 9 cm axis along y: tips toward +y
    wall = FixtureSpec(
        name="wall", size=(0.4, 0.02, 0.3), pose=Pose(position=(0.45, -0.05 + 0.045 + 0.0105, 0.15)), friction=0.5
    )
    spec = spec.model_copy(update={"objects": [box.model_copy(update={"pose": pose})], "fixtures": [wall]})
    goal = Pose(position=(0.45, 0.2, 0.045), orientation=quat_from_yaw(0.0))
    world, arm = world_and_arm(spec)
    try:
        result = run_step(world, arm, _rotate_request(goal))
        after = world.get_pose("box")
    finally:
        arm.close()
        world.close()
    assert not result.success and result.code is ErrorCode.push_stalled, result.message
    assert "did not rotate" in result.message or "not rotated" in result.message
    assert math.degrees(face_error(box, after.orientation, pose.orientation)) < 15.0, "it is still standing"
