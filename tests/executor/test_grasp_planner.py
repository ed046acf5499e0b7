"""The antipodal grasp planner on randomised small scenes: what is graspable, and why the rest is not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptpnp.benchmarks.common import default_camera, default_robot, default_table
from adaptpnp.benchmarks.edge import EDGE_Y, edge_table
from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.scene import FixtureSpec, ObjectSpec, SceneSpec, TargetSpec
from adaptpnp.geometry import quat_from_yaw
from adaptpnp.grasping import antipodal_pairs, object_mesh, plan_grasps
from adaptpnp.sim.world import World
from services.executor.arm import MAX_APERTURE_M, Arm


def one_object_scene(size: tuple[float, float, float], xy: tuple[float, float], yaw: float, **extra) -> SceneSpec:
    extra.setdefault("table", default_table())
    obj = ObjectSpec(
        name="obj", size=size, mass=0.1, pose=Pose(position=(*xy, size[2] / 2), orientation=quat_from_yaw(yaw))
    )
    return SceneSpec(
        robot=default_robot(),
        objects=[obj],
        camera=default_camera(),
        target=TargetSpec(object="obj", pose=Pose(position=(0.5, 0.0, size[2] / 2))),
        **extra,
    )


def random_placement(seed: int) -> tuple[tuple[float, float], float]:
    rng = np.random.default_rng([seed, 17])
    return (float(rng.uniform(0.35, 0.6)), float(rng.uniform(-0.2, 0.2))), float(rng.uniform(-math.pi, math.pi))


def plan_with_ik(spec: SceneSpec, seed: int):
    world = World(spec)
    arm = Arm(world, seed=seed)
    try:
        return plan_grasps(
            spec,
            "obj",
            world.object_poses(),
            ik=lambda pos, orn: arm.solve_ik(pos, orn, restarts=4),
            ik_cost=lambda q: float(np.linalg.norm(q)),
            seed=seed,
        )
    finally:
        arm.close()
        world.close()


def test_antipodal_pairs_of_a_box_squeeze_opposite_faces() -> None:
    spec = one_object_scene((0.05, 0.03, 0.02), (0.5, 0.0), 0.0)
    mesh = object_mesh(spec.objects[0], spec.objects[0].pose)
    _a, _b, widths, axes = antipodal_pairs(mesh, samples=300, cone_deg=15.0, seed=1)
    assert len(widths) > 50
    # every pair spans one of the three extents (opposite faces), up to the cone's slant
    for w, axis in zip(widths, axes, strict=True):
        axis = axis / np.linalg.norm(axis)
        extent = float(np.abs(axis) @ np.array([0.05, 0.03, 0.02]))
        assert extent - 1e-6 <= w <= extent / math.cos(math.radians(15.0)) + 1e-6


@pytest.mark.parametrize("seed", range(4))
def test_a_5cm_box_is_graspable_from_the_top(seed: int) -> None:
    xy, yaw = random_placement(seed)
    result = plan_with_ik(one_object_scene((0.05, 0.05, 0.05), xy, yaw), seed)
    assert result.found, result.reason
    best = result.grasps[0]
    assert best.kind == "top-down"
    assert best.width == pytest.approx(0.05, abs=0.004)
    assert best.com_distance < 0.015
    assert len(best.joints) == 7
    assert all(g.width <= MAX_APERTURE_M for g in result.grasps)


@pytest.mark.parametrize("seed", range(3))
def test_a_12cm_box_gives_no_grasp_naming_the_width(seed: int) -> None:
    xy, yaw = random_placement(seed)
    result = plan_grasps(one_object_scene((0.12, 0.12, 0.12), xy, yaw), "obj", {}, seed=seed)
    assert not result.found and result.code is ErrorCode.no_grasp_found
    assert "no antipodal pair narrower than 6.5 cm" in result.reason
    assert "12.0 cm across" in result.reason
    assert result.counts["narrow_pairs"] == 0


@pytest.mark.parametrize("seed", range(3))
def test_a_flush_card_gives_no_grasp_naming_the_table(seed: int) -> None:
    xy, yaw = random_placement(seed)
    result = plan_grasps(one_object_scene((0.12, 0.08, 0.01), xy, yaw), "obj", {}, seed=seed)
    assert not result.found and result.code is ErrorCode.no_grasp_found
    assert "collide with the table" in result.reason
    assert "lies flush on it, 1.0 cm thick" in result.reason
    assert result.counts["narrow_pairs"] > 0 and result.counts["collision_free"] == 0


@pytest.mark.parametrize("seed", range(3))
def test_an_overhanging_card_gets_a_side_grasp_on_the_overhang(seed: int) -> None:
    rng = np.random.default_rng([seed, 5])
    x = float(rng.uniform(0.45, 0.52))
    yaw = math.pi / 2 + float(rng.uniform(-0.15, 0.15))
    spec = one_object_scene((0.12, 0.08, 0.01), (x, EDGE_Y - 0.015), yaw, table=edge_table())  # 4.5 cm overhang
    edge = EDGE_Y
    result = plan_with_ik(spec, seed)
    assert result.found, result.reason
    best = result.grasps[0]
    assert best.kind == "side"
    assert best.width < 0.02  # across the card's thickness
    assert best.position[1] > edge, "the grasp is on the overhang"
    assert abs(best.approach[2]) < 0.2


def test_a_fixture_next_to_a_box_removes_the_grasps_it_blocks() -> None:
    base = one_object_scene((0.05, 0.05, 0.05), (0.5, 0.0), 0.0)
    free = plan_grasps(base, "obj", {}, seed=0, config=None)
    walls = [
        FixtureSpec(name="wall_a", size=(0.2, 0.01, 0.04), pose=Pose(position=(0.5, 0.032, 0.02))),
        FixtureSpec(name="wall_b", size=(0.2, 0.01, 0.04), pose=Pose(position=(0.5, -0.032, 0.02))),
    ]
    boxed = plan_grasps(base.model_copy(update={"fixtures": walls}), "obj", {}, seed=0)
    assert free.found and boxed.found, boxed.reason
    # with low walls 7 mm from its y faces, only grasps squeezing along x survive
    for g in boxed.grasps:
        closing = np.asarray(g.contacts[1]) - np.asarray(g.contacts[0])
        assert abs(closing[0]) > abs(closing[1])
    assert boxed.counts["collision_free"] < free.counts["collision_free"]
