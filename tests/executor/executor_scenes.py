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


def stop_scene(seed: int, kind: str = "lying") -> tuple[SceneSpec, tuple[float, float]]:
    """A box with a low fixed stop ahead of one of its side faces, randomised by ``seed``.

    ``kind``: ``"lying"``, the Box task's box lying (9 cm tall), the stop ahead along either horizontal axis,
    either side; ``"side"``, the same box on its 18 x 9 cm side (12 cm tall), the stop ahead along its
    18 cm axis (it stands up on end, 18 cm tall); ``"book"``, a 22 x 16 x 5.8 cm book lying flat, the stop
    ahead along its 16 cm axis (it stands up on its 22 x 5.8 cm spine). The stop is 0 to 4 cm beyond the
    face, 30 cm long: either a lip 1 to 2 cm deep and 0.3 to 0.5 cm tall (the stood-up box lands on it and
    the table, tilted by about atan(height / (box height - depth)), at most 4.1 degrees for the lying Box;
    ``"lying"`` only) or a step 15 cm deep and 0.5 to 1.5 cm tall that it lands on flat. Returns the scene and
    the unit push direction (xy) toward the stop.
    """
    import math

    import numpy as np

    from adaptpnp.contracts.common import Pose
    from adaptpnp.contracts.scene import FixtureSpec
    from adaptpnp.geometry import quat_from_axis_angle, quat_from_yaw, quat_multiply, quat_to_matrix

    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5709, len(kind)]))
    spec = box_scene(int(rng.integers(0, 5)) + 10 * seed)  # lying
    box = spec.objects[0]
    if kind == "side":
        x, y = box.pose.position[:2]
        q = quat_multiply(box.pose.orientation, quat_from_axis_angle((1.0, 0.0, 0.0), math.pi / 2))  # body y up
        box = box.model_copy(update={"pose": Pose(position=(x, y, box.size[1] / 2), orientation=q)})
    elif kind == "book":
        x, y = box.pose.position[:2]
        box = box.model_copy(
            update={"size": (0.22, 0.16, 0.058), "pose": box.pose.model_copy(update={"position": (x, y, 0.029)})}
        )
    elif kind != "lying":
        raise ValueError(f"unknown stop scene kind {kind!r}")
    m = quat_to_matrix(box.pose.orientation)
    axis = int(rng.integers(0, 2)) if kind == "lying" else (0 if kind == "side" else 1)
    u = float(rng.choice([-1.0, 1.0])) * m[:2, axis]
    u = u / np.linalg.norm(u)
    lip = kind == "lying" and bool(rng.random() < 0.5)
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
    update = {"name": f"stop-{kind}-{seed}", "objects": [box], "fixtures": [stop]}
    return spec.model_copy(update=update), (float(u[0]), float(u[1]))
