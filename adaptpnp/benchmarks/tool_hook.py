"""Tool Hook: the object lies beyond the arm's reach; grasp an L-shaped hook and pull the object into the target region.

Description
    A 5 cm cube block (0.2 kg) lies about 0.97 m in front of the Panda's base, beyond
    its reach (a top-down grasp there is more than 0.94 m from the shoulder: ``out_of_reach``).
    An L-shaped hook (0.1 kg, friction 0.8) lies on the table within reach, to the robot's right:
    a square 2.5 x 2.5 cm shaft 0.46 m long (the handle, graspable: narrower than 6 cm) with a
    0.15 m blade at its far end pointing left. The target region, a 0.14 x 0.14 m square drawn
    on the table, is within reach, between the robot and the block. The robot must grasp the hook
    by the handle, lower the blade behind the block with the shaft beside it, and pull the block
    into the region.

Randomisation (per seed, uniform)
    Block centre (0.97, 0.00) m +- 5 cm in x and y, yaw +- 30 degrees; target region centre
    (0.72, 0.00) m +- 3 cm in x and +- 5 cm in y. The hook's pose is fixed.

Success condition
    The block's centre lies inside the target region (the paper: "success is placing the target
    object into the designated region"); its orientation does not count.

Oracle plan
    ``push(block, place="target", tool="hook")`` (the tool skill grasps the hook first when it
    is not held, pulls the block with the blade, closed loop on the block's observed pose, and
    rests the hook back on the table), then ``release()``.

Deviation from the paper
    The paper's scene is in IsaacSim with its own assets; here the table is 1.2 x 1.2 m (top at
    z = 0, near edge at the base) so the block can lie beyond reach on it, and the cameras are
    fitted to that table (docs/scenes.md). The hook is a compound of two boxes whose mass is
    centred at its bounding-box centre (a simplification of the real L's centre of mass). The
    oracle plan has no separate ``grasp(hook)`` step: while a tool is held in the air, the twin
    (which has no arm) would see it fall and reject every sub-goal as ``disturbed``; the tool
    skill grasps the tool itself. The target randomisation is narrower in x (+- 3 cm) so the
    pulled block ends where the hand can still work the hook.
"""

from __future__ import annotations

import numpy as np

from adaptpnp.benchmarks import BenchmarkTask, register, scene_name
from adaptpnp.benchmarks.common import default_camera, default_cameras, default_robot, jitter
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.observation import SceneDescription
from adaptpnp.contracts.plan import PlanSkeleton, PlanStep, Primitive
from adaptpnp.contracts.scene import (
    BoxPart,
    CameraSpec,
    ObjectSpec,
    Region,
    SceneSpec,
    Shape,
    TableSpec,
    TargetSpec,
)
from adaptpnp.geometry import quat_from_yaw

BLOCK_SIZE = (0.05, 0.05, 0.05)
BLOCK_CENTER = (0.97, 0.00)
REGION_CENTER = (0.72, 0.00)
REGION_NOISE_M = (0.03, 0.05)
REGION_HALF_EXTENTS = (0.07, 0.07, 0.05)

#: Hook: square shaft (handle) along the body x axis, blade at the +x end pointing +y.
HOOK_SHAFT_LENGTH_M = 0.46
HOOK_BLADE_LENGTH_M = 0.15
HOOK_SECTION_M = 0.025
HOOK_POSE = (0.55, -0.25, 0.0)  # centre x, y, yaw (rad)


def tool_table() -> TableSpec:
    """A 1.2 x 1.2 m table whose near edge is at the robot base: the tool tasks need its far reaches."""
    return TableSpec(center=(0.6, 0.0), size=(1.2, 1.2), height=0.0, thickness=0.05, friction=0.5)


def tool_camera(width: int = 640, height: int = 480) -> CameraSpec:
    """The tool tasks' observation camera: the benchmark's oblique view fitted to the larger tool table."""
    return default_camera(tool_table(), width, height)


def hook_parts(length: float, blade: float, section: float) -> tuple[tuple[float, float, float], list[BoxPart]]:
    """An L: a shaft along x and a blade at the +x end reaching +y, centred on the bounding box."""
    shaft = BoxPart(size=(length, section, section), pose=Pose(position=(0.0, -blade / 2 + section / 2, 0.0)))
    head = BoxPart(size=(section, blade, section), pose=Pose(position=(length / 2 - section / 2, 0.0, 0.0)))
    return (length, blade, section), [shaft, head]


def make_hook(name: str = "hook", pose: tuple[float, float, float] = HOOK_POSE) -> ObjectSpec:
    """The L-shaped hook lying flat on the table."""
    size, parts = hook_parts(HOOK_SHAFT_LENGTH_M, HOOK_BLADE_LENGTH_M, HOOK_SECTION_M)
    return tool_object(name, size, parts, pose, color=(0.25, 0.35, 0.8, 1.0))


def tool_object(
    name: str,
    size: tuple[float, float, float],
    parts: list[BoxPart],
    pose: tuple[float, float, float],
    *,
    color: tuple[float, float, float, float],
) -> ObjectSpec:
    """A compound tool (0.1 kg, friction 0.8) lying flat on the table at (x, y, yaw)."""
    x, y, yaw = pose
    return ObjectSpec(
        name=name,
        shape=Shape.box,
        size=size,
        parts=parts,
        mass=0.1,
        friction=0.8,
        color=color,
        pose=Pose(position=(x, y, size[2] / 2), orientation=quat_from_yaw(yaw)),
    )


def tool_scene(
    seed: int,
    *,
    task: str,
    salt: int,
    block_center: tuple[float, float],
    region_center: tuple[float, float],
    region_noise_m: tuple[float, float],
    tool: ObjectSpec,
) -> SceneSpec:
    """A tool-use scene: the 5 cm block jittered as in the paper, a region target randomised in x and y, the tool."""
    rng = np.random.default_rng([seed, salt])
    x, y, yaw = jitter(rng, block_center)
    rx = region_center[0] + rng.uniform(-region_noise_m[0], region_noise_m[0])
    ry = region_center[1] + rng.uniform(-region_noise_m[1], region_noise_m[1])
    z = BLOCK_SIZE[2] / 2
    block = ObjectSpec(
        name="block",
        shape=Shape.box,
        size=BLOCK_SIZE,
        mass=0.2,
        friction=0.5,
        color=(0.85, 0.35, 0.2, 1.0),
        pose=Pose(position=(x, y, z), orientation=quat_from_yaw(yaw)),
    )
    return SceneSpec(
        name=scene_name(task, seed),
        kind="tool_use",
        robot=default_robot(),
        table=tool_table(),
        objects=[block, tool],
        **default_cameras(tool_table()),
        target=TargetSpec(
            object="block",
            region=Region(center=(float(rx), float(ry), z), half_extents=REGION_HALF_EXTENTS),
        ),
    )


def make_scene(seed: int) -> SceneSpec:
    """The Tool Hook scene for a seed."""
    return tool_scene(
        seed,
        task="tool_hook",
        salt=0x700C,
        block_center=BLOCK_CENTER,
        region_center=REGION_CENTER,
        region_noise_m=REGION_NOISE_M,
        tool=make_hook(),
    )


def oracle_plan(description: SceneDescription) -> PlanSkeleton:
    """Pull the object into the region with the hook (the tool skill grasps it), then let go of the hook."""
    obj = description.target_object
    tools = [b.name for b in description.bodies if b.role == "object" and b.name != obj]
    tool = "hook" if "hook" in tools else (tools[0] if tools else "hook")
    return PlanSkeleton(
        steps=[
            PlanStep(primitive=Primitive.push, object=obj, params={"place": "target", "tool": tool}),
            PlanStep(primitive=Primitive.release),
        ],
        reasoning=(
            f"'{obj}' lies beyond the arm's reach, and the target region is within reach; '{tool}' is a hook "
            "within reach. Grasp the hook by its handle, lower its blade behind the object and pull the object "
            "into the region, then let go of the hook."
        ),
    )


TASK = register(
    BenchmarkTask(
        name="tool_hook",
        kind="tool_use",
        description="Pull an object lying beyond the arm's reach into a target region with an L-shaped hook.",
        instruction="Bring the block into the yellow target region.",
        make_scene=make_scene,
        oracle_plan=oracle_plan,
    )
)

__all__ = ["TASK", "make_hook", "make_scene", "oracle_plan", "tool_camera", "tool_table"]
