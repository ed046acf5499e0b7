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
