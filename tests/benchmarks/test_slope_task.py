"""Slope task: a direct grasp of the flat card fails; pushed up the ramp (end overhanging) it is picked and placed."""

from __future__ import annotations

import math

import pytest

from adaptpnp.benchmarks import get
from adaptpnp.benchmarks.slope import (
    RAMP_ANGLE_RAD,
    RAMP_FOOT_Y,
    RAMP_HEIGHT_M,
    oracle_plan,
    push_subgoal,
)
from adaptpnp.benchmarks.wall import CARD_SIZE
from adaptpnp.contracts.common import ErrorCode
from adaptpnp.contracts.execution import EpisodeCreate
from adaptpnp.contracts.plan import Primitive
from adaptpnp.contracts.scene import orientation_error_deg, position_error_m
from adaptpnp.geometry import box_corners
from adaptpnp.sim.render import describe
from adaptpnp.sim.world import World
from services.executor.arm import Arm
from services.executor.episodes import EpisodeManager
from services.executor.skills import grasp
from services.executor.skills.base import axis_tilt as tilt
from tests.benchmarks.oracle_driver import card_chain

SEEDS = range(10)


def _world(seed: int) -> tuple[World, Arm]:
    world = World(get("slope").make_scene(seed))
    arm = Arm(world, seed=seed)
    world.settle(max_steps=240)
    return world, arm


def test_ramp_is_a_35_degree_rotated_box_at_least_5_cm_tall_flush_with_the_table() -> None:
    spec = get("slope").make_scene(0)
    assert spec == get("slope").make_scene(0)
    ramp = next(f for f in spec.fixtures if f.name == "ramp")
    corners = box_corners(ramp.pose.position, ramp.pose.orientation, ramp.size)
    assert corners[:, 2].max() >= 0.05 and RAMP_HEIGHT_M >= 0.05
    assert 25.0 <= math.degrees(RAMP_ANGLE_RAD) <= 35.0
    assert -0.002 <= corners[:, 2].min() < 0.0
    assert corners[:, 1].min() == pytest.approx(RAMP_FOOT_Y, abs=0.003)


def test_oracle_plan_pushes_onto_the_ramp_then_picks_and_places() -> None:
    world, arm = _world(1)
    try:
        plan = oracle_plan(describe(world))
    finally:
        arm.close()
        world.close()
    assert [s.primitive for s in plan.steps] == [Primitive.push, Primitive.grasp, Primitive.moveto, Primitive.release]
    assert plan.steps[0].params == {"place": "ramp"}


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


#: Seeds of the full oracle sequence: all ten reach the target (measured with the side-grasp placing tilted about the
#: card's far edge, the lift up and back along the approach and the room below the fingers measured above the
#: target pad; before these only 0, 1, 2, 6 and 8 did; 0 and 9 slid on release while the pad was not counted).
#: Seeds 2 and 4 missed by 3.04 / 3.13 cm after the world-frame push (d1a8c48) until the release opened the fingers
#: gradually: let go at once they sprang apart and flicked the pinched card 1-2 cm (docs/executor.md).
ORACLE_SEEDS = list(SEEDS)


@pytest.mark.slow
@pytest.mark.parametrize("seed", ORACLE_SEEDS)
def test_push_up_the_ramp_then_grasp_carry_release_reaches_the_target(seed: int) -> None:
    spec = get("slope").make_scene(seed)
    manager = EpisodeManager(max_episodes=1)
    eid = f"slope-oracle-{seed}"
    manager.create(EpisodeCreate(episode_id=eid, scene=spec, seed=seed))
    try:
        goal = push_subgoal(float(spec.object("card").pose.position[0]))
        for request in card_chain(goal, spec.target.pose):
            primitive = request.step.primitive
            fb = manager.execute(eid, request)
            assert fb.success, (primitive, fb.error)
            if primitive is Primitive.push:
                pose = manager.observation(eid, depth=False).object_poses["card"]
                # lying on the ramp, its low edge off the table and its raised end about 9 cm up
                assert abs(tilt(pose) - RAMP_ANGLE_RAD) < math.radians(5.0)
                corners = box_corners(pose.position, pose.orientation, CARD_SIZE)
                assert corners[:, 2].min() > 0.01 and corners[:, 2].max() > 0.08
        final = manager.observation(eid, depth=False).object_poses["card"]
        target = spec.target.pose
        assert position_error_m(final.position, target.position) <= spec.target.tolerances.position_m
        assert (
            orientation_error_deg(spec.object("card"), final.orientation, target.orientation)
            <= spec.target.tolerances.orientation_deg
        )
    finally:
        manager.delete(eid)
