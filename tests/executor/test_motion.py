"""Motion planning: RRT-Connect finds a way around a wall fixture, and the executed motion never touches it."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.scene import FixtureSpec, SceneSpec
from adaptpnp.geometry import quat_from_yaw
from services.executor.arm import MotionError, top_down_orientation
from services.executor.motion import MotionPlanner
from services.executor.skills import grasp, moveto, release
from tests.executor.executor_scenes import narrow_box_scene, world_and_arm

WALL = FixtureSpec(name="wall", size=(0.3, 0.02, 0.4), pose=Pose(position=(0.5, 0.05, 0.2)))


def walled(spec: SceneSpec, wall: FixtureSpec = WALL) -> SceneSpec:
    return spec.model_copy(update={"fixtures": [wall]})


def record_contacts(world, arm, names: list[str]) -> list[tuple[str, str]]:  # type: ignore[no-untyped-def]
    """Wrap the world's stepping so every physics step records arm or object contacts with the wall."""
    hits: list[tuple[str, str]] = []
    step = world.step

    def checked(n: int = 1) -> None:
        for _ in range(n):
            step(1)
            if arm.contacts("wall"):
                hits.append(("arm", "wall"))
            for name in names:
                if world.contact_points(name, "wall"):
                    hits.append((name, "wall"))

    world.step = checked
    return hits


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rrt_connect_goes_around_a_wall_and_the_executed_path_never_touches_it(seed: int) -> None:
    spec = walled(narrow_box_scene(seed))
    world, arm = world_and_arm(spec, seed)
    try:
        orn = top_down_orientation(0.0)
        q_start = arm.solve_ik((0.5, -0.12, 0.12), orn, restarts=4)
        q_goal = arm.solve_ik((0.5, 0.22, 0.12), orn, restarts=4)
        arm.move_to_home()
        arm.ensure_ready()
        arm.move_joints(q_start)
        planner = MotionPlanner(arm, spec, world.object_poses())
        try:
            assert not planner.segment_valid(q_start, q_goal), "the straight joint move would cross the wall"
            path = planner.plan(q_start, q_goal, time_budget_s=3.0, seed=seed)
            assert len(path) > 2
            assert all(planner.segment_valid(a, b, step=0.01) for a, b in itertools.pairwise(path))
        finally:
            planner.close()
        hits = record_contacts(world, arm, [])
        arm.follow_joint_path(path[1:])
        assert not hits, f"the executed path touched the wall {len(hits)} times"
        tcp, _ = arm.tcp_pose()
        assert np.linalg.norm(tcp - np.array([0.5, 0.22, 0.12])) < 0.01
    finally:
        arm.close()
        world.close()


def test_a_goal_inside_a_fixture_is_a_collision_error_naming_it() -> None:
    spec = walled(narrow_box_scene(0))
    world, arm = world_and_arm(spec)
    try:
        q_goal = arm.solve_ik((0.5, 0.05, 0.3), top_down_orientation(0.0), restarts=4)
        planner = MotionPlanner(arm, spec, world.object_poses())
        try:
            with pytest.raises(MotionError) as err:
                planner.plan(arm.joint_positions(), q_goal, time_budget_s=0.5)
        finally:
            planner.close()
        assert err.value.code is ErrorCode.collision
        assert "goal configuration" in err.value.message and "wall" in err.value.message
    finally:
        arm.close()
        world.close()


def test_moveto_carries_a_box_over_or_around_a_wall_without_touching_it() -> None:
    base = narrow_box_scene(0)
    spec = walled(base, FixtureSpec(name="wall", size=(0.3, 0.02, 0.2), pose=Pose(position=(0.45, 0.02, 0.1))))
    world, arm = world_and_arm(spec)
    try:
        assert grasp(world, arm, "box").success
        hits = record_contacts(world, arm, ["box"])
        goal = Pose(position=(0.45, 0.16, 0.03), orientation=quat_from_yaw(0.3))
        result = moveto(world, arm, "box", goal)
        assert result.success, result.message
        assert not hits, f"arm or box touched the wall: {hits[:3]}"
        assert release(world, arm).success
        assert np.linalg.norm(np.asarray(world.get_pose("box").position[:2]) - goal.position[:2]) < 0.02
    finally:
        arm.close()
        world.close()


def test_planning_is_reproducible_for_a_seed() -> None:
    spec = walled(narrow_box_scene(0))
    world, arm = world_and_arm(spec)
    try:
        orn = top_down_orientation(0.0)
        q_start = arm.solve_ik((0.5, -0.12, 0.12), orn, restarts=4)
        q_goal = arm.solve_ik((0.5, 0.22, 0.12), orn, restarts=4)
        paths = []
        for _ in range(2):
            planner = MotionPlanner(arm, spec, world.object_poses())
            try:
                paths.append(planner.plan(q_start, q_goal, seed=7))
            finally:
                planner.close()
        assert len(paths[0]) == len(paths[1])
        assert all(np.allclose(a, b) for a, b in zip(paths[0], paths[1], strict=True))
    finally:
        arm.close()
        world.close()


def test_a_held_object_touching_the_arm_itself_is_a_collision_but_one_in_the_fingers_is_not() -> None:
    """Regression (Book task): a detour swept the carried book into the shoulder, which pried it loose."""
    import pybullet as p

    from adaptpnp.geometry import pose_invert, pose_multiply
    from services.executor.motion import SELF_NAME

    spec = narrow_box_scene(0)
    world, arm = world_and_arm(spec)
    try:
        q = arm.solve_ik((0.5, 0.0, 0.2), top_down_orientation(0.0), restarts=4)
        tcp = arm.fk(q)
        probe = MotionPlanner(arm, spec, world.object_poses())
        try:
            probe._set(q)
            cid = probe.collider.client
            shoulder = p.getLinkState(probe.robot, 2, computeForwardKinematics=True, physicsClientId=cid)
        finally:
            probe.close()
        cases = {
            "in the fingers": ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)),
            "at the shoulder": pose_multiply(pose_invert(tcp), (shoulder[4], (0.0, 0.0, 0.0, 1.0))),
        }
        hits = {}
        for label, in_hand in cases.items():
            planner = MotionPlanner(arm, spec, world.object_poses(), held="box", held_in_hand=in_hand)
            try:
                hits[label] = planner.collisions(q)
            finally:
                planner.close()
        assert SELF_NAME not in hits["in the fingers"], hits
        assert SELF_NAME in hits["at the shoulder"], hits
    finally:
        arm.close()
        world.close()
