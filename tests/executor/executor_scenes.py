"""Scenes and builders shared by the executor tests."""

from __future__ import annotations

from adaptpnp.benchmarks import get
from adaptpnp.contracts.scene import SceneSpec
from adaptpnp.sim.world import World
from services.executor.arm import Arm


def box_scene(seed: int) -> SceneSpec:
    """The Box benchmark scene of a seed."""
    return get("box").make_scene(seed)


def narrow_box_scene(seed: int, width: float = 0.05) -> SceneSpec:
    """The Box scene with the box narrowed to ``width`` across its y axis (graspable from above)."""
    spec = box_scene(seed)
    obj = spec.objects[0].model_copy(update={"size": (0.16, width, 0.06), "mass": 0.3})
    return spec.model_copy(update={"objects": [obj]})


def world_and_arm(spec: SceneSpec, seed: int = 0) -> tuple[World, Arm]:
    """A settled world with the Panda at its home pose."""
    world = World(spec)
    arm = Arm(world, seed=seed)
    world.settle(max_steps=240)
    return world, arm


def stop_scene(seed: int) -> tuple[SceneSpec, tuple[float, float]]:
    """A lying Box scene with a low fixed stop ahead of one of its side faces, randomised by ``seed``.

    The box (the Box task's, lying) has a stop ahead along one of its horizontal axes (either sign, either
    axis), 0 to 4 cm beyond the face, 30 cm long: either a lip 1 to 2 cm deep and 0.3 to 0.5 cm tall (the
    stood-up box lands on it and the table, tilted by about atan(height / (box height - depth)), at most
    4.1 degrees) or a step 15 cm deep and 0.5 to 1.5 cm tall that it lands on flat. Returns the scene and
    the unit push direction (xy) toward the stop.
    """
    import math

    import numpy as np

    from adaptpnp.contracts.common import Pose
    from adaptpnp.contracts.scene import FixtureSpec
    from adaptpnp.geometry import quat_from_yaw, quat_to_matrix

    rng = np.random.default_rng([seed, 0x5709])
    spec = box_scene(int(rng.integers(0, 5)) + 10 * seed)  # lying
    box = spec.objects[0]
    m = quat_to_matrix(box.pose.orientation)
    axis = int(rng.integers(0, 2))
    u = float(rng.choice([-1.0, 1.0])) * m[:2, axis]
    u = u / np.linalg.norm(u)
    lip = bool(rng.random() < 0.5)
    depth = float(rng.uniform(0.01, 0.02)) if lip else 0.15
    height = float(rng.uniform(0.003, 0.005)) if lip else float(rng.uniform(0.005, 0.015))
    gap = float(rng.uniform(0.0, 0.04))
    c = np.asarray(box.pose.position[:2]) + u * (box.size[axis] / 2 + gap + depth / 2)
    stop = FixtureSpec(
        name="stop",
        size=(depth, 0.3, height),
        pose=Pose(position=(float(c[0]), float(c[1]), height / 2), orientation=quat_from_yaw(math.atan2(u[1], u[0]))),
        friction=0.5,
    )
    return spec.model_copy(update={"name": f"stop-{seed}", "fixtures": [stop]}), (float(u[0]), float(u[1]))
