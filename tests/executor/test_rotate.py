"""The rotate skill: edge choice, failure modes, tipping a standing box onto its face, and standing a lying box
up over a low fixed stop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptpnp.benchmarks import box as box_task
from adaptpnp.benchmarks import get
from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.scene import FixtureSpec, ObjectSpec
from adaptpnp.geometry import quat_from_axis_angle, quat_from_yaw, quat_multiply, quat_to_matrix
from adaptpnp.pivot import find_stop, stood_up_center
from services.executor.skills import run_step
from services.executor.skills.base import lowest_point_z
from services.executor.skills.tipping import face_error, tip_plans
from tests.executor.executor_scenes import stop_scene, world_and_arm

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


def test_standing_up_without_a_support_fails_before_anything_moves() -> None:
    spec = get("box").make_scene(0)  # lying, no fixtures: nothing to pivot against
    world, arm = world_and_arm(spec)
    try:
        before = world.get_pose("box")
        up = Pose(position=(0.5, 0.0, 0.09), orientation=standing(0.0))
        result = run_step(world, arm, _rotate_request(up))
        assert not result.success and result.code is ErrorCode.push_stalled
        assert "support" in result.message and "nothing was moved" in result.message
        assert result.actions == 0
        same = run_step(world, arm, _rotate_request(spec.target.pose))
        assert same.success and same.actions == 0, "already on the sub-goal's face: nothing to do"
        assert math.dist(world.get_pose("box").position, before.position) < 1e-3
    finally:
        arm.close()
        world.close()


def test_a_stop_is_a_low_fixture_at_the_leading_edge_and_a_wall_is_not() -> None:
    spec, u = stop_scene(0)
    box = spec.objects[0]
    stop = find_stop(spec, box, box.pose, u, max_height=0.03)
    assert stop is not None and stop.fixture == "stop" and stop.coverage == 1.0
    assert 0.003 <= stop.height <= 0.015 and 0.0 <= stop.gap <= 0.04 + 1e-9
    assert find_stop(spec, box, box.pose, (-u[0], -u[1]), max_height=0.03) is None, "nothing behind it"
    assert find_stop(spec, box, box.pose, u, max_height=stop.height - 0.001) is None, "too tall: a wall"
    fixture = spec.fixtures[0]
    far = fixture.model_copy(update={"pose": fixture.pose.model_copy(update={"position": (9.0, 9.0, 0.01)})})
    assert find_stop(spec.model_copy(update={"fixtures": [far]}), box, box.pose, u, max_height=0.03) is None

    def shaped(height: float, depth: float):  # type: ignore[no-untyped-def]
        near = np.asarray(fixture.pose.position[:2]) - np.asarray(u) * fixture.size[0] / 2  # the near face
        c = near + np.asarray(u) * depth / 2
        return spec.model_copy(
            update={
                "fixtures": [
                    fixture.model_copy(
                        update={
                            "size": (depth, 0.3, height),
                            "pose": fixture.pose.model_copy(update={"position": (c[0], c[1], height / 2)}),
                        }
                    )
                ]
            }
        )

    step = find_stop(shaped(0.012, 0.15), box, box.pose, u, max_height=0.03)
    assert step is not None and step.landing_tilt == 0.0, "a step under the whole new face: it lands flat"
    lip = find_stop(shaped(0.004, 0.015), box, box.pose, u, max_height=0.03)
    assert lip is not None and math.degrees(lip.landing_tilt) == pytest.approx(
        math.degrees(math.atan2(0.004, box.size[2] - 0.015)), abs=0.5
    )
    assert find_stop(shaped(0.012, 0.015), box, box.pose, u, max_height=0.03) is None, "a lip that would tilt it 9 deg"


@pytest.mark.parametrize("seed", [0, 1])
def test_enough_friction_to_the_table_holds_the_edge_without_a_stop(seed: int) -> None:
    spec = get("box").make_scene(seed)  # lying; a rubbery table (1.0 x 1.0) instead of a stop
    spec = spec.model_copy(update={"table": spec.table.model_copy(update={"friction": 1.0})})
    box = spec.objects[0]
    m = quat_to_matrix(box.pose.orientation)
    u = m[:2, 1] / np.linalg.norm(m[:2, 1])  # along the 12 cm axis: onto the 18 x 9 side, 12 cm tall
    q = quat_multiply(quat_from_axis_angle((-u[1], u[0], 0.0), math.pi / 2), box.pose.orientation)
    c = np.asarray(box.pose.position[:2]) + u * (0.06 + 0.045)
    goal = Pose(position=(c[0], c[1], 0.06), orientation=q)
    world, arm = world_and_arm(spec, seed)
    try:
        result = run_step(world, arm, _rotate_request(goal), seed=seed)
        pose = world.get_pose("box")
    finally:
        arm.close()
        world.close()
    assert result.success, result.message + "\n" + "\n".join(result.log)
    assert any("friction holding the support edge" in line for line in result.log)
    assert math.degrees(face_error(box, pose.orientation, q)) < 10.0
    assert pose.position[2] == pytest.approx(0.06, abs=0.003)


def _stood_up_goal(spec, u):  # type: ignore[no-untyped-def]
    box = spec.objects[0]
    tip_axis = np.array([-u[1], u[0], 0.0])
    q = quat_multiply(quat_from_axis_angle(tip_axis, math.pi / 2), box.pose.orientation)
    stop = find_stop(spec, box, box.pose, u, max_height=0.03)
    x, y = stood_up_center(box, box.pose, u, stop)
    return Pose(position=(x, y, 0.1), orientation=q)


@pytest.mark.parametrize(
    ("kind", "seed"), [("lying", s) for s in range(6)] + [("side", 0), ("side", 1), ("book", 0), ("book", 1)]
)
def test_rotate_stands_a_box_up_over_a_low_stop(kind: str, seed: int) -> None:
    spec, u = stop_scene(seed, kind)
    box = spec.objects[0]
    goal = _stood_up_goal(spec, u)
    world, arm = world_and_arm(spec, seed)
    try:
        result = run_step(world, arm, _rotate_request(goal), seed=seed)
        pose = world.get_pose("box")
    finally:
        arm.close()
        world.close()
    assert result.success, result.message + "\n" + "\n".join(result.log)
    assert any("standing up over 'stop'" in line for line in result.log)
    assert math.degrees(face_error(box, pose.orientation, goal.orientation)) < 10.0
    assert lowest_point_z(box, pose) < 0.016, "resting on the table or on the stop"
    assert math.dist(pose.position[:2], goal.position[:2]) < 0.04, "it landed where the pivot puts it"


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
