"""Tool Pusher: the target region lies beyond the arm's reach; grasp a pusher stick and push the object into it.

Description
    A 5 cm cube block (0.2 kg) lies within reach, about 0.66 m in front of the Panda's
    base. The target region, a 0.14 x 0.14 m square drawn on the table, lies about 0.97 m out,
    beyond the arm's reach: the block can be grasped, but not carried or pushed there by hand
    (``out_of_reach``). A pusher stick (0.1 kg, friction 0.8) lies on the table within reach, to
    the robot's right: a square 2.5 x 2.5 cm shaft 0.32 m long (the handle, graspable: narrower
    than 6 cm) ending in a 10 cm wide, 2 cm thick pad (a T). The robot must grasp the stick by the
    handle and push the block with the pad into the far region.

Randomisation (per seed, uniform)
    Block centre (0.66, 0.00) m +- 5 cm in x and y, yaw +- 30 degrees; target region centre
    (0.97, 0.00) m +- 1.5 cm in x and +- 5 cm in y. The stick's pose is fixed.

Success condition
    The block's centre lies inside the target region (the paper: "success is placing the target
    object into the designated region"); its orientation does not count.

Oracle plan
    ``push(block, place="target", tool="pusher")`` (the tool skill grasps the stick first when it
    is not held, pushes the block with the pad, closed loop on the block's observed pose, and
    rests the stick back on the table), then ``release()``.

Deviation from the paper
    The table is 1.2 x 1.2 m (top at z = 0, near edge at the base) so the far region fits on it,
    and the cameras are fitted to that table (docs/scenes.md). The stick has a small pad at its
    end (a T-shaped push bar, as in the paper's related work) so pushes through the block's centre
    stay stable; its mass is centred at its bounding-box centre. The oracle plan has no separate
    ``grasp(pusher)`` step: while a tool is held in the air, the twin (which has no arm) would see
    it fall and reject every sub-goal as ``disturbed``; the tool skill grasps the tool itself. The
    region's x randomisation is narrower (+- 1.5 cm) so it stays beyond reach by hand yet within
    reach of the stick.
"""

from __future__ import annotations

from adaptpnp.benchmarks import BenchmarkTask, register
from adaptpnp.benchmarks.tool_hook import tool_object, tool_scene
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.observation import SceneDescription
from adaptpnp.contracts.plan import PlanSkeleton, PlanStep, Primitive
from adaptpnp.contracts.scene import BoxPart, ObjectSpec, SceneSpec

BLOCK_SIZE = (0.05, 0.05, 0.05)
BLOCK_CENTER = (0.66, 0.00)
REGION_CENTER = (0.97, 0.00)
REGION_NOISE_M = (0.015, 0.05)
REGION_HALF_EXTENTS = (0.07, 0.07, 0.05)

#: Pusher: square shaft (handle) along the body x axis, a pad across its +x end.
PUSHER_SHAFT_LENGTH_M = 0.32
PUSHER_PAD_WIDTH_M = 0.10
PUSHER_PAD_THICKNESS_M = 0.02
PUSHER_SECTION_M = 0.025
PUSHER_POSE = (0.45, -0.25, 0.0)  # centre x, y, yaw (rad)


def pusher_parts(
    length: float, pad_width: float, pad_thickness: float, section: float
) -> tuple[tuple[float, float, float], list[BoxPart]]:
    """A T: a shaft along x and a pad across its +x end, centred on the bounding box."""
    shaft = BoxPart(size=(length - pad_thickness, section, section), pose=Pose(position=(-pad_thickness / 2, 0, 0)))
    pad = BoxPart(size=(pad_thickness, pad_width, section), pose=Pose(position=(length / 2 - pad_thickness / 2, 0, 0)))
    return (length, pad_width, section), [shaft, pad]


def make_pusher(name: str = "pusher", pose: tuple[float, float, float] = PUSHER_POSE) -> ObjectSpec:
    """The T-shaped pusher stick lying flat on the table."""
    size, parts = pusher_parts(PUSHER_SHAFT_LENGTH_M, PUSHER_PAD_WIDTH_M, PUSHER_PAD_THICKNESS_M, PUSHER_SECTION_M)
    return tool_object(name, size, parts, pose, color=(0.3, 0.7, 0.35, 1.0))


def make_scene(seed: int) -> SceneSpec:
    """The Tool Pusher scene for a seed."""
    return tool_scene(
        seed,
        task="tool_pusher",
        salt=0x9054,
        block_center=BLOCK_CENTER,
        region_center=REGION_CENTER,
        region_noise_m=REGION_NOISE_M,
        tool=make_pusher(),
    )


def oracle_plan(description: SceneDescription) -> PlanSkeleton:
    """Push the object into the far region with the stick (the tool skill grasps it), then let go of the stick."""
    obj = description.target_object
    tools = [b.name for b in description.bodies if b.role == "object" and b.name != obj]
    tool = "pusher" if "pusher" in tools else (tools[0] if tools else "pusher")
    return PlanSkeleton(
        steps=[
            PlanStep(primitive=Primitive.push, object=obj, params={"place": "target", "tool": tool}),
            PlanStep(primitive=Primitive.release),
        ],
        reasoning=(
            f"The target region lies beyond the arm's reach, so '{obj}' cannot be carried or pushed there by hand; "
            f"'{tool}' is a push stick within reach. Grasp it by its handle and push '{obj}' with its pad into the "
            "region, then let go of the stick."
        ),
    )


TASK = register(
    BenchmarkTask(
        name="tool_pusher",
        kind="tool_use",
        description="Push an object into a target region beyond the arm's reach with a T-shaped pusher stick.",
        instruction="Bring the block into the yellow target region.",
        make_scene=make_scene,
        oracle_plan=oracle_plan,
    )
)

__all__ = ["TASK", "make_pusher", "make_scene", "oracle_plan"]
