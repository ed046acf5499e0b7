"""Slope task: a direct grasp of the flat card fails, and pushing it part-way up the ramp tilts it over a gap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptpnp.benchmarks import get
from adaptpnp.benchmarks.slope import (
    RAMP_ANGLE_RAD,
    RAMP_FOOT_X,
    RAMP_HEIGHT_M,
    oracle_plan,
    push_subgoal,
)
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
    world = World(get("slope").make_scene(seed))
    arm = Arm(world, seed=seed)
    world.settle(max_steps=240)
    return world, arm


def test_ramp_is_a_30_degree_rotated_box_at_least_5_cm_tall_flush_with_the_table() -> None:
    spec = get("slope").make_scene(0)
    assert spec == get("slope").make_scene(0)
    ramp = next(f for f in spec.fixtures if f.name == "ramp")
    corners = box_corners(ramp.pose.position, ramp.pose.orientation, ramp.size)
    assert corners[:, 2].max() >= 0.05 and RAMP_HEIGHT_M >= 0.05
    assert 25.0 <= math.degrees(RAMP_ANGLE_RAD) <= 35.0
    assert -0.002 <= corners[:, 2].min() < 0.0
    assert corners[:, 0].min() == pytest.approx(RAMP_FOOT_X, abs=0.003)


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


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_push_onto_the_ramp_tilts_the_card_and_opens_a_gap_under_it(seed: int) -> None:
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
        rot = quat_to_matrix(pose.orientation)
        # tilted up the ramp, front end raised at least 4.5 cm, back edge still on the table,
        # within 20 degrees of square to the ramp
        assert math.radians(15.0) < tilt(pose) < math.radians(25.0)
        assert corners[:, 2].max() > 0.045
        assert corners[:, 2].min() > -0.002 and corners[:, 2].min() < 0.004
        assert abs(rot[1, 0]) < math.sin(math.radians(20.0))
        # a gap under the raised card: its underside stands at least 1 cm above the ramp's foot
        u, n = rot[:, 0], rot[:, 2]
        bottom = np.asarray(pose.position) - (CARD_SIZE[2] / 2) * n * np.sign(n[2])
        s_foot = (RAMP_FOOT_X - bottom[0]) / u[0]
        assert bottom[2] + s_foot * u[2] > 0.01
        assert np.linalg.norm(np.asarray(pose.position[:2]) - np.asarray(subgoal.position[:2])) < 0.02
    finally:
        arm.close()
        world.close()
