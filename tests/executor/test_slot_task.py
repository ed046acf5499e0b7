"""Slot task: a direct grasp of the flat card fails, and pushing it over the table edge stands it in the slot."""

from __future__ import annotations

import math

import pytest

from adaptpnp.benchmarks import get
from adaptpnp.benchmarks.slot import SLOT_WIDTH_M, TABLE_EDGE_X, oracle_plan, push_subgoal
from adaptpnp.benchmarks.wall import CARD_SIZE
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
    world = World(get("slot").make_scene(seed))
    arm = Arm(world, seed=seed)
    world.settle(max_steps=240)
    return world, arm


def test_slot_lies_past_the_table_edge_and_the_card_starts_on_the_table() -> None:
    spec = get("slot").make_scene(2)
    assert spec == get("slot").make_scene(2)
    assert spec.table.center[0] + spec.table.size[0] / 2 == pytest.approx(TABLE_EDGE_X)
    for fixture in spec.fixtures:
        corners = box_corners(fixture.pose.position, fixture.pose.orientation, fixture.size)
        assert corners[:, 0].min() >= TABLE_EDGE_X - 1e-9
    card = spec.objects[0]
    corners = box_corners(card.pose.position, card.pose.orientation, card.size)
    assert corners[:, 0].max() < TABLE_EDGE_X - 0.03


def test_oracle_plan_pushes_into_the_slot_then_picks_and_places() -> None:
    world, arm = _world(2)
    try:
        plan = oracle_plan(describe(world))
    finally:
        arm.close()
        world.close()
    assert [s.primitive for s in plan.steps] == [Primitive.push, Primitive.grasp, Primitive.moveto, Primitive.release]
    assert plan.steps[0].params == {"place": "slot"}


@pytest.mark.parametrize("seed", SEEDS)
def test_direct_grasp_of_the_flat_card_finds_no_grasp(seed: int) -> None:
    world, arm = _world(seed)
    try:
        result = grasp(world, arm, "card")
        assert not result.success
        assert result.code is ErrorCode.no_grasp_found, result.message
    finally:
        arm.close()
        world.close()


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_push_over_the_edge_stands_the_card_in_the_slot(seed: int) -> None:
    world, arm = _world(seed)
    try:
        subgoal = push_subgoal(float(world.get_pose("card").position[1]))
        result = push(
            world, arm, "card", subgoal, position_tolerance_m=0.015, orientation_tolerance_deg=180.0, seed=seed
        )
        assert result.success, result.message
        world.settle(max_steps=240)
        pose = world.get_pose("card")
        corners = box_corners(pose.position, pose.orientation, CARD_SIZE)
        long_axis = quat_to_matrix(pose.orientation)[:, 0]
        # in the slot: the bottom well below the table top, inside the slot's width, the card standing
        # (at most ~30 degrees from vertical), its long side along the slot, the top edge above the table
        assert corners[:, 2].min() < -0.04
        assert TABLE_EDGE_X - 0.005 < float(pose.position[0]) < TABLE_EDGE_X + SLOT_WIDTH_M
        assert tilt(pose) > math.radians(55.0)
        assert abs(long_axis[2]) < math.sin(math.radians(8.0)) and abs(long_axis[1]) > math.cos(math.radians(10.0))
        assert corners[:, 2].max() > 0.012
    finally:
        arm.close()
        world.close()
