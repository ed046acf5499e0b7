"""The push skill: geometry of contacts and the walking skeleton's acceptance on the Box task."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.scene import FixtureSpec, ObjectSpec
from adaptpnp.geometry import quat_from_axis_angle, quat_from_yaw
from services.executor.arm import FINGERTIP_HALF_EXTENTS_M
from services.executor.skills import push
from services.executor.skills.base import orientation_error, position_error, signed_yaw_error
from services.executor.skills.planar import contact_samples, first_contact, footprint, ray_exit
from services.executor.skills.push import PushConfig, plan_translation, rotation_candidates
from services.executor.skills.push import _tilted_goal_shortfall as tilted_goal_shortfall
from tests.executor.executor_scenes import box_scene, world_and_arm

BOX = ObjectSpec(name="box", size=(0.16, 0.12, 0.06), mass=0.5, pose=Pose(position=(0.5, 0.0, 0.03)))


def test_signed_yaw_error_uses_the_boxs_half_turn_symmetry() -> None:
    target = Pose(position=(0.5, 0.0, 0.03), orientation=quat_from_yaw(0.0))
    turned = Pose(position=(0.5, 0.0, 0.03), orientation=quat_from_yaw(math.radians(170)))
    assert math.degrees(signed_yaw_error(BOX, turned, target)) == pytest.approx(10.0, abs=1e-6)
    assert math.degrees(orientation_error(BOX, turned, target)) == pytest.approx(10.0, abs=1e-6)
    other = Pose(position=(0.5, 0.0, 0.03), orientation=quat_from_yaw(math.radians(-20)))
    assert math.degrees(signed_yaw_error(BOX, other, target)) == pytest.approx(20.0, abs=1e-6)


def test_translation_pushes_on_the_face_opposite_the_motion_through_the_centre() -> None:
    pose = Pose(position=(0.5, 0.0, 0.03), orientation=quat_from_yaw(0.3))
    hull = footprint(BOX, pose)
    center = np.array([0.5, 0.0])
    target = np.array([0.6, 0.1])
    plan = plan_translation(hull, center, target, 0.03, PushConfig())
    u = (target - center) / np.linalg.norm(target - center)
    assert np.allclose(plan.direction, u)
    # contact on the line through the centre, behind it, where the pusher's 5.2 cm face first meets the outline
    # (at or before the line's exit from it: a corner within the face's width is met first), and the start point
    # further behind on the same line
    exit_point, _ = ray_exit(hull, center, -u)
    assert abs(float((plan.contact - exit_point) @ np.array([-u[1], u[0]]))) < 1e-9
    assert float(plan.contact @ u) == pytest.approx(first_contact(hull, center, u, FINGERTIP_HALF_EXTENTS_M[0]))
    assert float(plan.contact @ u) <= float(exit_point @ u) + 1e-12
    assert float(plan.contact @ u) < float(exit_point @ u) - 0.005, "at 0.3 rad a corner is met 5 mm or more early"
    assert float((plan.contact - center) @ u) < 0
    back = plan.contact - plan.start
    assert abs(float(back @ np.array([-u[1], u[0]]))) < 1e-9
    assert float(back @ u) >= 0.04


def test_rotation_candidates_turn_the_right_way() -> None:
    pose = Pose(position=(0.5, 0.0, 0.03), orientation=quat_from_yaw(0.0))
    hull = footprint(BOX, pose)
    center = np.array([0.5, 0.0])
    pts, _ = contact_samples(hull, spacing=0.008, margin=0.016)
    assert len(pts) > 20
    for sign in (1.0, -1.0):
        cands = rotation_candidates(hull, center, sign * 0.3, center, PushConfig(), seed=0)
        assert cands, "some face point must turn the box"
        for _, pt, n, lever in cands:
            r = pt - center
            assert sign * (r[0] * n[1] - r[1] * n[0]) > 0
            assert lever > 0
        # the best candidate pushes near the end of a long face (the longest lever)
        assert cands[0][3] == pytest.approx(0.08 - 0.016, abs=0.002)


def test_push_refuses_a_subgoal_beyond_reach() -> None:
    world, arm = world_and_arm(box_scene(0))
    try:
        far = Pose(position=(1.4, 0.0, 0.03))
        result = push(world, arm, "box", far)
        assert not result.success and result.code is ErrorCode.out_of_reach
        assert "1.4" in result.message
    finally:
        arm.close()
        world.close()


def test_a_box_pushed_over_the_table_edge_is_reported_fallen() -> None:
    world, arm = world_and_arm(box_scene(0))
    try:
        result = push(world, arm, "box", Pose(position=(0.45, 0.66, 0.03)))
        assert not result.success and result.code is ErrorCode.object_fell, result.message
        assert "fell off the table" in result.message
        assert world.get_pose("box").position[2] < -0.1, "what happened, happened: nothing is rolled back"
    finally:
        arm.close()
        world.close()


def test_a_box_blocked_by_a_wall_is_reported_stalled() -> None:
    spec = box_scene(0)
    wall = FixtureSpec(name="wall", size=(0.04, 0.5, 0.1), pose=Pose(position=(0.6, 0.0, 0.05)))
    spec = spec.model_copy(update={"fixtures": [wall]})
    world, arm = world_and_arm(spec)
    try:
        result = push(world, arm, "box", Pose(position=(0.72, -0.1, 0.03)))
        assert not result.success and result.code is ErrorCode.push_stalled, result.message
        assert world.get_pose("box").position[0] < 0.6
    finally:
        arm.close()
        world.close()


def test_the_time_budget_is_enforced() -> None:
    spec = box_scene(1)
    world, arm = world_and_arm(spec)
    try:
        result = push(world, arm, "box", spec.target.pose, time_budget_s=4.0)
        assert not result.success and result.code is ErrorCode.timeout
        assert "4 s" in result.message
    finally:
        arm.close()
        world.close()


@pytest.mark.parametrize("seed", range(5))
def test_push_aligns_the_box_with_its_target(seed: int) -> None:
    """Walking-skeleton acceptance: within the task's 3 cm / 10 degrees on seeds 0-4."""
    spec = box_scene(seed)
    world, arm = world_and_arm(spec, seed)
    try:
        t0 = time.perf_counter()
        result = push(world, arm, "box", spec.target.pose, seed=seed)
        wall = time.perf_counter() - t0
        pose = world.get_pose("box")
        d = position_error(pose, spec.target.pose)
        e = math.degrees(orientation_error(spec.objects[0], pose, spec.target.pose))
        print(
            f"box seed {seed}: success={result.success} pushes={result.actions} position error {d * 100:.2f} cm, "
            f"orientation error {e:.2f} deg, sim {world.sim_time:.1f} s, wall {wall:.1f} s"
        )
        assert result.success, result.message
        assert d < 0.03 and e < 10.0
        assert d <= 0.015 + 1e-9 and e <= 5.0 + 1e-9, "the skill stops only under the request's tighter thresholds"
        assert wall < 60.0
    finally:
        arm.close()
        world.close()


def test_a_turned_over_box_lying_flat_is_flat_to_the_push() -> None:
    """A box (or card) turned over, z axis down, lies flat: its tilt is 0, and a tilted turned-over pose leans the
    same way as its upright twin; a carry may set a card down like that, and the push must then align its heading
    fully (it used to count as tilted 180 degrees up a fixture and judged only within the fixture's slack)."""
    from adaptpnp.geometry import quat_from_axis_angle, quat_multiply
    from services.executor.skills.push import tilt, tilt_axis

    over = quat_from_axis_angle((1.0, 0.0, 0.0), math.pi)
    flat = Pose(position=(0.5, 0.0, 0.03), orientation=quat_multiply(quat_from_yaw(0.4), over))
    assert tilt(flat) == pytest.approx(0.0, abs=1e-9)
    lean = quat_from_axis_angle((0.0, 1.0, 0.0), math.radians(50))
    upright = Pose(position=(0.5, 0.0, 0.03), orientation=lean)
    turned = Pose(position=(0.5, 0.0, 0.03), orientation=quat_multiply(lean, over))
    assert tilt(turned) == pytest.approx(math.radians(50)) == pytest.approx(tilt(upright))
    assert np.allclose(tilt_axis(turned), tilt_axis(upright))

    spec = box_scene(0)
    box = spec.objects[0]
    start = Pose(position=box.pose.position, orientation=quat_multiply(quat_from_yaw(0.2), over))
    spec = spec.model_copy(update={"objects": [box.model_copy(update={"pose": start})]})
    goal = Pose(
        position=(start.position[0] + 0.01, start.position[1], start.position[2]),
        orientation=quat_multiply(quat_from_yaw(0.2 + math.radians(12.0)), over),
    )
    world, arm = world_and_arm(spec)
    try:
        assert math.degrees(orientation_error(box, world.get_pose("box"), goal)) > 10.0
        result = push(world, arm, "box", goal, seed=0)
        assert result.success, result.message
        assert result.actions >= 1, "a 12 degree heading error is not aligned"
        assert math.degrees(orientation_error(box, world.get_pose("box"), goal)) <= 5.0 + 1e-9
    finally:
        arm.close()
        world.close()


@pytest.mark.parametrize("seed", [2003])
def test_a_card_set_down_off_its_target_on_a_pad_is_pushed_onto_it(seed: int) -> None:
    """The Edge card placed 1.5 cm and 15 degrees off its target on the 2 cm pad (the offline Edge seed 2003's
    carry left it so), pushed at its own height above the pad: 4 pushes, before the fingertips stayed 8 mm above
    the table, pushed the pad and stalled (8 pushes, 4.3 cm / 21.8 deg)."""
    from adaptpnp.benchmarks import get
    from adaptpnp.geometry import quat_multiply

    spec = get("edge").make_scene(seed)
    goal = spec.target.pose
    assert goal is not None
    turn = float(np.random.default_rng(seed).uniform(0, 2 * math.pi))
    start = Pose(
        position=(
            goal.position[0] + 0.015 * math.cos(turn),
            goal.position[1] + 0.015 * math.sin(turn),
            goal.position[2] + 0.001,
        ),
        orientation=quat_multiply(quat_from_yaw(math.radians(15)), goal.orientation),
    )
    card = spec.object("card").model_copy(update={"pose": start})
    spec = spec.model_copy(update={"objects": [card]})
    world, arm = world_and_arm(spec, seed)
    try:
        result = push(world, arm, "card", goal, position_tolerance_m=0.015, orientation_tolerance_deg=5.0, seed=seed)
        pose = world.get_pose("card")
        assert result.success, result.message
        assert position_error(pose, goal, planar=True) <= 0.015 + 1e-9
        assert orientation_error(card, pose, goal) <= math.radians(5.0) + 1e-9
    finally:
        arm.close()
        world.close()


def test_the_jam_window_is_a_pusher_advance_not_a_count() -> None:
    """Three control periods at the default 0.12 m/s and 240 Hz (5 mm of advance); fewer when faster, more when
    slower: the same travel against the limit, whatever the speed or the physics rate."""
    from adaptpnp.sim.world import World
    from services.executor.skills.push import jam_waypoints

    world = World(box_scene(0))
    try:
        assert jam_waypoints(world, PushConfig()) == 3
        assert jam_waypoints(world, PushConfig(speed=0.15)) == 2
        assert jam_waypoints(world, PushConfig(speed=0.06)) == 5
    finally:
        world.close()


def test_a_stall_short_of_a_tilted_goal_says_what_is_missing() -> None:
    """A card 0.1 cm and 0 deg from a tilted sub-goal was reported stalled with nothing else said (Slot family
    5006): the message names the tilt and the shortfall along the push that keep the goal unmet."""
    up = np.array([0.0, 0.0, 1.0])
    flat = Pose(position=(0.5, 0.0, 0.005))
    leaning = Pose(position=(0.5, 0.0, 0.02), orientation=quat_from_axis_angle((1.0, 0.0, 0.0), math.radians(36)))
    said = tilted_goal_shortfall(flat, leaning, up, short=0.02)
    assert "tilted 0 deg against the sub-goal's 36" in said and "2.0 cm short" in said
    assert tilted_goal_shortfall(leaning, leaning, up, short=0.0) == ""


def test_the_friction_radius_and_the_limit_surface_lever() -> None:
    """c, the mean distance of a footprint from its centre (a square's is 0.3826 x its side), and the push length
    per radian: r + 0.03 m by default, r + c^2 / r with the derived law (yaw_lever_offset_m=None)."""
    from services.executor.skills.planar import friction_radius
    from services.executor.skills.push import effective_lever

    square = np.array([[-0.05, -0.05], [0.05, -0.05], [0.05, 0.05], [-0.05, 0.05]])
    assert friction_radius(square, np.zeros(2)) == pytest.approx(0.38259 * 0.1, rel=1e-3)
    card = np.array([[-0.06, -0.04], [0.06, -0.04], [0.06, 0.04], [-0.06, 0.04]])
    c = friction_radius(card, np.zeros(2))
    assert 0.035 < c < 0.042
    assert effective_lever(0.044, c, PushConfig()) == pytest.approx(0.074)
    derived = effective_lever(0.044, c, PushConfig(yaw_lever_offset_m=None))
    assert derived == pytest.approx(0.044 + c * c / 0.044)
