"""Rounded meshes pushed: the outline is the contact hull's, and a mesh resting on a stable pose that puts no body
axis up lies flat (it used to count as a goal tilted on a fixture and was never turned)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptpnp.contracts import SceneSpec
from adaptpnp.contracts.scene import Shape
from adaptpnp.geometry import box_corners, quat_to_matrix
from adaptpnp_cli.mesh_scenes import mesh_scene
from services.executor.skills import push
from services.executor.skills.base import orientation_error, position_error
from services.executor.skills.planar import convex_hull, footprint
from services.executor.skills.push import TILTED_GOAL_RAD, resting_axis, tilt
from tests.executor.executor_scenes import world_and_arm


def duck_on_its_side(seed: int) -> SceneSpec:
    """The duck in its likeliest resting pose (on its side, 37%) at the mesh scene of ``seed``."""
    return SceneSpec.model_validate(mesh_scene("duck", seed, rest=0)["scene"]["spec"])


def test_a_duck_on_its_side_lies_flat_and_its_outline_is_its_hull() -> None:
    spec = duck_on_its_side(0)
    duck = spec.objects[0]
    assert duck.shape is Shape.mesh
    m = np.abs(quat_to_matrix(duck.pose.orientation))
    # its nearest body axis is 15 degrees off vertical: measured about it, the pose (and the goal) lean more than the
    # 5 degrees that make a goal tilted on a fixture
    assert math.acos(float(m[2].max())) > TILTED_GOAL_RAD
    up = resting_axis(duck, duck.pose)
    assert tilt(duck.pose, up) == pytest.approx(0.0, abs=1e-9)
    assert spec.target.pose is not None and tilt(spec.target.pose, up) < math.radians(1.0), "the goal lies flat too"
    hull = footprint(duck, duck.pose)
    box = box_corners(duck.pose.position, duck.pose.orientation, duck.size)[:, :2]

    def area(poly: np.ndarray) -> float:
        x, y = poly[:, 0], poly[:, 1]
        return 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))

    assert area(hull) < 0.8 * area(convex_hull(box)), "the hull's outline is well inside the box's"


@pytest.mark.parametrize("seed", range(2))
def test_a_duck_on_its_side_is_pushed_to_its_target(seed: int) -> None:
    spec = duck_on_its_side(seed)
    duck, goal = spec.objects[0], spec.target.pose
    assert goal is not None
    world, arm = world_and_arm(spec, seed)
    try:
        result = push(world, arm, duck.name, goal, position_tolerance_m=0.02, orientation_tolerance_deg=8.0, seed=seed)
        pose = world.get_pose(duck.name)
        d = position_error(pose, goal, planar=True)
        e = math.degrees(orientation_error(duck, pose, goal))
        assert result.success, result.message
        assert d <= 0.02 + 1e-9 and e <= 8.0 + 1e-9, (d, e)
    finally:
        arm.close()
        world.close()
