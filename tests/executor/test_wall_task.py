"""Wall task: a direct grasp of the flat card fails, and pushing it into the chamfered wall tilts it up."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptpnp.benchmarks import get
from adaptpnp.benchmarks.wall import CARD_SIZE, CHAMFER_HEIGHT_M, WALL_FACE_X, oracle_plan, push_subgoal
from adaptpnp.contracts.common import ErrorCode
from adaptpnp.contracts.plan import Primitive
from adaptpnp.geometry import box_corners, quat_to_matrix
from adaptpnp.sim.render import describe
from adaptpnp.sim.world import World
from services.executor.arm import Arm
from services.executor.skills import grasp, push
from services.executor.skills.base import tilt

SEEDS = range(10)


def _world(seed: int) -> tuple[World, Arm]:
    world = World(get("wall").make_scene(seed))
    arm = Arm(world, seed=seed)
    world.settle(max_steps=240)
    return world, arm


def test_scene_is_seeded_and_has_the_wall_and_its_chamfer() -> None:
    a, b = get("wall").make_scene(3), get("wall").make_scene(3)
    assert a == b
    assert a != get("wall").make_scene(4)
    assert {f.name for f in a.fixtures} == {"wall", "chamfer"}
    chamfer = next(f for f in a.fixtures if f.name == "chamfer")
    corners = box_corners(chamfer.pose.position, chamfer.pose.orientation, chamfer.size)
    assert corners[:, 2].max() == pytest.approx(CHAMFER_HEIGHT_M, abs=0.003)
    assert corners[:, 0].max() <= WALL_FACE_X + 0.003


def test_oracle_plan_pushes_to_the_wall_then_picks_and_places() -> None:
    world, arm = _world(0)
    try:
        plan = oracle_plan(describe(world))
    finally:
        arm.close()
        world.close()
    assert [s.primitive for s in plan.steps] == [Primitive.push, Primitive.grasp, Primitive.moveto, Primitive.release]
    assert plan.steps[0].params == {"place": "wall"} and plan.steps[2].params == {"place": "target"}


@pytest.mark.parametrize("seed", SEEDS)
def test_direct_grasp_of_the_flat_card_finds_no_grasp(seed: int) -> None:
    world, arm = _world(seed)
    try:
        result = grasp(world, arm, "card")
        assert not result.success
        assert result.code is ErrorCode.no_grasp_found, result.message
        assert float(world.get_pose("card").position[2]) == pytest.approx(CARD_SIZE[2] / 2, abs=0.002)
    finally:
        arm.close()
        world.close()


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_push_into_the_wall_rides_the_card_up_the_chamfer(seed: int) -> None:
    world, arm = _world(seed)
    try:
        subgoal = push_subgoal(float(world.get_pose("card").position[1]))
        result = push(
            world, arm, "card", subgoal, position_tolerance_m=0.015, orientation_tolerance_deg=30.0, seed=seed
        )
        assert result.success, result.message
        world.settle(max_steps=240)
        pose = world.get_pose("card")
        corners = box_corners(pose.position, pose.orientation, CARD_SIZE)
        long_axis = quat_to_matrix(pose.orientation)[:, 0]
        # tilted up (front end raised at least 2.5 cm), within 15 degrees of square to the wall,
        # the front edge at the wall's foot
        assert math.radians(6.0) < tilt(pose) < math.radians(20.0)
        assert corners[:, 2].max() > 0.028
        assert abs(long_axis[1]) < math.sin(math.radians(15.0))
        assert WALL_FACE_X - 0.03 < corners[:, 0].max() <= WALL_FACE_X + 0.002
        assert corners[:, 2].min() > -0.002
        assert np.linalg.norm(np.asarray(pose.position[:2]) - np.asarray(subgoal.position[:2])) < 0.02
    finally:
        arm.close()
        world.close()


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_without_the_chamfer_the_card_jams_flat_against_the_bare_wall(seed: int) -> None:
    spec = get("wall").make_scene(seed)
    bare = spec.model_copy(update={"fixtures": [f for f in spec.fixtures if f.name != "chamfer"]})
    world = World(bare)
    arm = Arm(world, seed=seed)
    try:
        world.settle(max_steps=240)
        subgoal = push_subgoal(float(world.get_pose("card").position[1]))
        result = push(
            world, arm, "card", subgoal, position_tolerance_m=0.015, orientation_tolerance_deg=30.0, seed=seed
        )
        world.settle(max_steps=240)
        pose = world.get_pose("card")
        # the push may even report its planar sub-goal reached, but the card stays flat: nothing to take
        assert tilt(pose) < math.radians(3.0), result.message
        corners = box_corners(pose.position, pose.orientation, CARD_SIZE)
        assert corners[:, 0].max() > WALL_FACE_X - 0.01  # it reached the wall and stopped there, flat
    finally:
        arm.close()
        world.close()
