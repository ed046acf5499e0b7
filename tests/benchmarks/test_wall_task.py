"""Wall task: a direct grasp of the flat card fails; pushed onto the low wall's 60-degree face it is picked, placed."""

from __future__ import annotations

import math

import pytest

from adaptpnp.benchmarks import get
from adaptpnp.benchmarks.wall import CARD_SIZE, CHAMFER_HEIGHT_M, WALL_FACE_Y, oracle_plan, push_subgoal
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
    world = World(get("wall").make_scene(seed))
    arm = Arm(world, seed=seed)
    world.settle(max_steps=240)
    return world, arm


def test_scene_is_seeded_and_has_the_wall_and_its_chamfer() -> None:
    a, b = get("wall").make_scene(3), get("wall").make_scene(3)
    assert a == b
    assert a != get("wall").make_scene(4)
    assert {f.name for f in a.fixtures} == {"wall", "chamfer", "pad"}
    chamfer = next(f for f in a.fixtures if f.name == "chamfer")
    corners = box_corners(chamfer.pose.position, chamfer.pose.orientation, chamfer.size)
    assert corners[:, 2].max() == pytest.approx(CHAMFER_HEIGHT_M, abs=0.003)
    assert corners[:, 1].max() <= WALL_FACE_Y + 0.003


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


#: Seeds of the full oracle sequence: all ten reach the target (measured at 6593134). Seed 2 was left out before
#: moveto chose a place pose the release can withdraw from: with the target on the pad (y about -0.30 m) the
#: finger under the card could not withdraw after the release (ik_failure).
ORACLE_SEEDS = list(SEEDS)


@pytest.mark.slow
@pytest.mark.parametrize("seed", ORACLE_SEEDS)
def test_push_onto_the_wall_then_grasp_carry_release_reaches_the_target(seed: int) -> None:
    spec = get("wall").make_scene(seed)
    manager = EpisodeManager(max_episodes=1)
    eid = f"wall-oracle-{seed}"
    manager.create(EpisodeCreate(episode_id=eid, scene=spec, seed=seed))
    try:
        goal = push_subgoal(float(spec.object("card").pose.position[0]))
        for request in card_chain(goal, spec.target.pose):
            primitive = request.step.primitive
            fb = manager.execute(eid, request)
            assert fb.success, (primitive, fb.error)
            if primitive is Primitive.push:
                pose = manager.observation(eid, depth=False).object_poses["card"]
                assert math.radians(40.0) < tilt(pose) < math.radians(65.0)
                corners = box_corners(pose.position, pose.orientation, CARD_SIZE)
                assert corners[:, 2].max() > CHAMFER_HEIGHT_M + 0.04  # the top end well clear of the wall
        final = manager.observation(eid, depth=False).object_poses["card"]
        target = spec.target.pose
        assert position_error_m(final.position, target.position) <= spec.target.tolerances.position_m
        assert (
            orientation_error_deg(spec.object("card"), final.orientation, target.orientation)
            <= spec.target.tolerances.orientation_deg
        )
    finally:
        manager.delete(eid)
