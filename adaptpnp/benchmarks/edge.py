"""Edge: a card too thin to grasp flat is slid over a table edge, grasped on the overhang and placed on a target.

Description
    A 0.12 x 0.08 x 0.015 m card (50 g) lies flat on the table about 15 cm from its +y edge, its long
    axis roughly across the edge. Lying flush, 1.5 cm thick, it cannot be grasped: the only antipodal
    pairs narrow enough for the 8 cm aperture are top-to-bottom, and every gripper pose on them puts a
    finger into the table. It must be pushed (closed fingertips low over the table) until about 4 cm
    overhangs the edge, then grasped from the side on the overhang, carried to its translucent target
    pose elsewhere on the table and released.

    Oracle plan: ``push(card, place="nearest table edge")``, ``grasp(card)``,
    ``moveto(card, place="target")``, ``release()``.

Randomisation (per seed, uniform)
    Initial centre (0.50, 0.25) m +- 5 cm in x and y (so 10-20 cm from the edge at y = 0.40 m), heading
    90 degrees (long axis along y) +- 30 degrees; target centre (0.45, -0.15) m +- 5 cm in x and y,
    heading +- 30 degrees about a long axis along x, lying flat on a 20 x 20 cm pad 2 cm tall.

Success condition
    Card centre within 3 cm of the target centre and geodesic orientation error under 10 degrees,
    minimised over the card's symmetries (turned 180 degrees about any of its axes counts as aligned).

Deviation from the paper
    The paper does not give the card's size, mass or the table; this table is 1.0 x 0.8 m (edges at
    y = +-0.40 m rather than the default 1.2 m width) so that the overhang is within the Panda's
    dexterous workspace for a side grasp. The card is 1.5 cm thick rather than the study's 1 cm: the
    push skill keeps the fingertips 8 mm above the table (the arm never commands them below 3 mm,
    not the study's 1.5 mm), and they slide over a 1 cm card without moving it. A side grasp has a
    finger under the card and the hand hangs about 10 cm below it, so moveto sets the card down
    tilted 30-65 degrees on its far edge above the target and it falls flat when released (its centre
    drops almost straight down). The target lies on a pad 2 cm tall (``common.target_pad``): with the target
    on the table a single push along it solved the task (measured with the offline planner), and the
    card, 1.5 cm thick, is blocked by the pad's step.
"""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.benchmarks import BenchmarkTask, register, scene_name
from adaptpnp.benchmarks.common import PAD_HEIGHT_M, default_cameras, default_robot, jitter, target_pad
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.observation import SceneDescription
from adaptpnp.contracts.plan import PlanSkeleton, PlanStep, Primitive
from adaptpnp.contracts.scene import ObjectSpec, SceneSpec, Shape, TableSpec, TargetSpec, Tolerances
from adaptpnp.geometry import quat_from_yaw

CARD_SIZE = (0.12, 0.08, 0.015)
CARD_MASS_KG = 0.05
TABLE_SIZE = (1.0, 0.8)
TABLE_CENTER = (0.5, 0.0)
#: World y of the table edge the card starts near.
EDGE_Y = TABLE_CENTER[1] + TABLE_SIZE[1] / 2
INITIAL_CENTER = (0.50, EDGE_Y - 0.15)
INITIAL_YAW = math.pi / 2
TARGET_CENTER = (0.45, -0.15)
#: How far the card should overhang the edge before the grasp, metres.
OVERHANG_M = 0.045


def edge_table() -> TableSpec:
    """The 1.0 x 0.8 m table of this task."""
    return TableSpec(center=TABLE_CENTER, size=TABLE_SIZE, height=0.0, thickness=0.05, friction=0.5)


def make_scene(seed: int) -> SceneSpec:
    """The Edge scene for a seed."""
    rng = np.random.default_rng([seed, 0xED6E])
    x, y, yaw = jitter(rng, INITIAL_CENTER, INITIAL_YAW)
    tx, ty, tyaw = jitter(rng, TARGET_CENTER)
    z = CARD_SIZE[2] / 2
    card = ObjectSpec(
        name="card",
        shape=Shape.box,
        size=CARD_SIZE,
        mass=CARD_MASS_KG,
        friction=0.5,
        color=(0.2, 0.45, 0.85, 1.0),
        pose=Pose(position=(x, y, z), orientation=quat_from_yaw(yaw)),
    )
    return SceneSpec(
        name=scene_name("edge", seed),
        kind="extrinsic_dexterity",
        robot=default_robot(),
        table=edge_table(),
        fixtures=[target_pad(TARGET_CENTER)],
        objects=[card],
        **default_cameras(edge_table()),
        target=TargetSpec(
            object="card",
            pose=Pose(position=(tx, ty, PAD_HEIGHT_M + z), orientation=quat_from_yaw(tyaw)),
            tolerances=Tolerances(position_m=0.03, orientation_deg=10.0),
        ),
    )


def overhang_subgoal(
    spec: SceneSpec, pose: Pose | None = None, *, name: str = "card", overhang_m: float = OVERHANG_M
) -> Pose:
    """A push sub-goal with the card's long axis across the nearest table edge and ``overhang_m`` beyond it.

    The stand-in for the grounding helper's "nearest table edge" anchor: the edge nearest the card's
    centre, the card turned (of its two symmetric headings, the nearer) so its long axis is normal to it.
    """
    obj = spec.object(name)
    pose = pose or obj.pose
    t = spec.table
    x, y = pose.position[0], pose.position[1]
    edges = {
        "+x": (t.center[0] + t.size[0] / 2 - x, (1.0, 0.0)),
        "-x": (x - (t.center[0] - t.size[0] / 2), (-1.0, 0.0)),
        "+y": (t.center[1] + t.size[1] / 2 - y, (0.0, 1.0)),
        "-y": (y - (t.center[1] - t.size[1] / 2), (0.0, -1.0)),
    }
    # the robot stands at the -x edge: never push towards it
    edges.pop("-x")
    _, (nx, ny) = min(edges.values(), key=lambda row: row[0])
    half_long = max(obj.size[0], obj.size[1]) / 2
    inset = half_long - overhang_m  # centre this far inside the edge
    if nx:
        edge = t.center[0] + nx * t.size[0] / 2
        gx, gy = edge - nx * inset, y
    else:
        edge = t.center[1] + ny * t.size[1] / 2
        gx, gy = x, edge - ny * inset
    heading = math.atan2(ny, nx) if obj.size[0] >= obj.size[1] else math.atan2(ny, nx) + math.pi / 2
    return Pose(position=(gx, gy, pose.position[2]), orientation=quat_from_yaw(heading))


def oracle_plan(description: SceneDescription) -> PlanSkeleton:
    """The known-correct plan: slide the card over the nearest edge, grasp the overhang, carry, release."""
    card = description.target_object
    return PlanSkeleton(
        steps=[
            PlanStep(primitive=Primitive.push, object=card, params={"place": "nearest table edge"}),
            PlanStep(primitive=Primitive.grasp, object=card),
            PlanStep(primitive=Primitive.moveto, object=card, params={"place": "target"}),
            PlanStep(primitive=Primitive.release),
        ],
        reasoning=(
            f"The {card} lies flush on the table and is too thin to grasp flat, so it is first pushed until part "
            "of it overhangs the nearest table edge; the overhang is then grasped from the side, carried to the "
            "target pose and released."
        ),
    )


TASK = register(
    BenchmarkTask(
        name="edge",
        kind="extrinsic_dexterity",
        description="Slide a card too thin to grasp over a table edge, grasp the overhang and place it on a target.",
        instruction="Move the card to the translucent target pose.",
        make_scene=make_scene,
        oracle_plan=oracle_plan,
    )
)
