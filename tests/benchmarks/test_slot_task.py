"""Slot task: a direct grasp of the flat card fails; pushed over the edge it stands in the slot, is picked, placed."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache

import pytest

from adaptpnp.benchmarks import get
from adaptpnp.benchmarks.slot import (
    BACKSTOP_ABOVE_TABLE_M,
    SLOT_WIDTH_M,
    TABLE_EDGE_X,
    floor_z,
    oracle_plan,
    push_subgoal,
)
from adaptpnp.benchmarks.wall import CARD_SIZE
from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.execution import EpisodeCreate
from adaptpnp.contracts.plan import Primitive
from adaptpnp.contracts.scene import orientation_error_deg, position_error_m
from adaptpnp.geometry import box_corners, quat_to_matrix
from adaptpnp.sim.render import describe
from adaptpnp.sim.world import World
from services.executor.arm import Arm
from services.executor.episodes import EpisodeManager
from services.executor.skills import grasp
from services.executor.skills.base import axis_tilt as tilt
from tests.benchmarks.oracle_driver import card_chain

SEEDS = range(10)


def _world(seed: int) -> tuple[World, Arm]:
    world = World(get("slot").make_scene(seed))
    arm = Arm(world, seed=seed)
    world.settle(max_steps=240)
    return world, arm


def test_slot_lies_past_the_table_edge_its_floor_falls_toward_the_table_and_the_card_starts_on_it() -> None:
    spec = get("slot").make_scene(2)
    assert spec == get("slot").make_scene(2)
    assert spec != get("slot").make_scene(3)
    assert spec.table.center[0] + spec.table.size[0] / 2 == pytest.approx(TABLE_EDGE_X)
    for fixture in (f for f in spec.fixtures if f.name != "pad"):  # the target pad stands on the table
        corners = box_corners(fixture.pose.position, fixture.pose.orientation, fixture.size)
        assert corners[:, 0].min() >= TABLE_EDGE_X - 1e-9
    backstop = next(f for f in spec.fixtures if f.name == "slot")
    top = box_corners(backstop.pose.position, backstop.pose.orientation, backstop.size)[:, 2].max()
    assert top == pytest.approx(BACKSTOP_ABOVE_TABLE_M)
    assert floor_z(TABLE_EDGE_X) < floor_z(TABLE_EDGE_X + SLOT_WIDTH_M) < 0.0  # lowest at the table's face
    card = spec.objects[0]
    corners = box_corners(card.pose.position, card.pose.orientation, card.size)
    assert corners[:, 0].max() < TABLE_EDGE_X - 0.03


def test_push_subgoal_stands_the_card_on_the_floor_against_the_table_face() -> None:
    goal = push_subgoal(0.01)
    corners = box_corners(goal.position, goal.orientation, CARD_SIZE)
    assert math.degrees(tilt(goal)) == pytest.approx(90.0, abs=1e-6)
    assert corners[:, 0].min() == pytest.approx(TABLE_EDGE_X, abs=1e-6)
    # the lower edge on the floor (which rises from the table's face: the front corner touches it, the back one
    # is 3 mm above it)
    assert min(float(c[2]) - floor_z(float(c[0])) for c in corners) == pytest.approx(0.0, abs=1e-4)
    assert corners[:, 2].min() < floor_z(TABLE_EDGE_X) + 0.004
    assert corners[:, 2].max() > 0.035  # the top edge well out of the slot
    assert goal.position[1] == pytest.approx(0.01)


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


@dataclass
class Episode:
    """What one oracle run did: per-step outcomes, the card after the push, the final errors."""

    seed: int
    steps: list[tuple[Primitive, bool, str]] = field(default_factory=list)
    pushed: Pose | None = None
    position_error_m: float = math.inf
    orientation_error_deg: float = math.inf

    @property
    def success(self) -> bool:
        return (
            len(self.steps) == 4
            and all(ok for _, ok, _ in self.steps)
            and self.position_error_m <= 0.03
            and (self.orientation_error_deg <= 10.0)
        )


@cache
def oracle_episode(seed: int) -> Episode:
    """push(card -> push_subgoal) -> grasp -> moveto(target) -> release through the executor's episodes."""
    spec = get("slot").make_scene(seed)
    manager = EpisodeManager(max_episodes=1)
    eid = f"slot-oracle-{seed}"
    manager.create(EpisodeCreate(episode_id=eid, scene=spec, seed=seed))
    run = Episode(seed)
    try:
        goal = push_subgoal(float(spec.object("card").pose.position[1]))
        for request in card_chain(goal, spec.target.pose):
            primitive = request.step.primitive
            fb = manager.execute(eid, request)
            run.steps.append((primitive, fb.success, fb.error.message if fb.error else ""))
            if primitive is Primitive.push:
                run.pushed = manager.observation(eid, depth=False).object_poses["card"]
            if not fb.success:
                break
        final = manager.observation(eid, depth=False).object_poses["card"]
        target = spec.target.pose
        run.position_error_m = position_error_m(final.position, target.position)
        run.orientation_error_deg = orientation_error_deg(spec.object("card"), final.orientation, target.orientation)
    finally:
        manager.delete(eid)
    return run


@pytest.mark.slow
def test_oracle_sequence_reaches_the_target_on_at_least_9_of_10_seeds() -> None:
    runs = [oracle_episode(seed) for seed in SEEDS]
    report = "; ".join(
        f"seed {r.seed}: {[(p.value, ok) for p, ok, _ in r.steps]} {r.position_error_m * 100:.1f} cm "
        f"{r.orientation_error_deg:.1f} deg"
        for r in runs
    )
    assert sum(r.success for r in runs) >= 9, report


@pytest.mark.slow
def test_each_successful_push_leaves_the_card_standing_in_the_slot_with_its_top_out() -> None:
    runs = [oracle_episode(seed) for seed in SEEDS]
    pushed = [r for r in runs if r.steps and r.steps[0][1]]
    assert len(pushed) >= 9
    for r in pushed:
        assert r.pushed is not None
        corners = box_corners(r.pushed.position, r.pushed.orientation, CARD_SIZE)
        long_axis = quat_to_matrix(r.pushed.orientation)[:, 0]
        # in the slot, standing within the push's 8-degree tilt tolerance of upright, long side along the slot,
        # the top edge high enough for the fingers over the table and over the backstop
        assert TABLE_EDGE_X < float(r.pushed.position[0]) < TABLE_EDGE_X + SLOT_WIDTH_M, r.seed
        assert abs(math.degrees(tilt(r.pushed)) - 90.0) <= 8.0, r.seed
        assert abs(long_axis[2]) < math.sin(math.radians(8.0)) and abs(long_axis[1]) > math.cos(math.radians(10.0))
        assert corners[:, 2].min() < -0.035 and corners[:, 2].max() > 0.035, r.seed
        # after a successful push, the grasp, the carry and the release all succeed
        assert [ok for _, ok, _ in r.steps] == [True] * 4, (r.seed, r.steps)
