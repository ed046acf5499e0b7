"""Slot: a thin card lying flat is pushed over the table's edge so it tips into a slot and stands up in it.

Description
    A 0.12 x 0.08 x 0.013 m card (50 g) lies flat on a table whose far edge is at x = 0.62 m. Past
    the edge runs a slot 5.5 cm wide: its floor, 4.5 cm below the table top at the table's face,
    rises at 14 degrees toward a backstop that stands 1 cm above the table. Lying flat, the card is
    too wide for the 8 cm aperture from above and too thin to pinch off the table
    (``no_grasp_found``). Pushed across its width over the edge, the card pivots on the edge once
    its centre passes it, drops into the slot and its lower edge slides down the slippery floor
    back against the table's face: the card ends standing upright against the face, its long side
    along the slot and its top edge 3.8 cm above the table, and the grasp planner finds a top-down
    pinch across the card's thickness (one finger over the table, the other in the 4.2 cm gap to the
    backstop). Oracle plan: ``push(card, place="slot")``, ``grasp(card)``,
    ``moveto(card, place="target")``, ``release()``.

Randomisation (per seed, uniform)
    Card centre (0.47, 0.00) m +- 5 cm in x and y, heading 90 +- 30 degrees (long side along the
    edge); target centre (0.40, 0.26) m +- 5 cm, heading +- 30 degrees, lying flat on the target pad.

Success condition
    Card centre within 3 cm of the target centre and geodesic orientation error under 10 degrees,
    minimised over the card's symmetries.

Deviation from the paper
    - The target lies on a 20 x 20 cm pad 2 cm tall (``common.target_pad``), not on the table: without it a
      single push along the table to a flat target solved the task (measured with the offline planner),
      so the grasp was not needed; the card (1.3-1.5 cm thick) is blocked by the pad's step.
    - The table is 0.62 m deep (x from 0 to 0.62 m) and 10 cm thick so that its far edge, and the
      slot past it, are within the arm's reach. The slot is built from static boxes beyond the
      edge: a thin floor plate and a backstop from below the floor to 1 cm above the table top.
    - The slot's shape is chosen so the card ends where a gripper can take it. A narrow slot (4 cm)
      jams the card flat against the backstop before its centre passes the edge, and a flat floor
      lets the card's lower edge slide out to the backstop, so it ends leaning back on the table's
      edge 40-50 degrees from vertical with its top 2-3 cm up, where the palm (21 cm along the
      closing axis) hits the table. The floor therefore slopes down toward the table's face and is
      slippery (friction 0.05, acting as 0.06 with the card), and the backstop is low (1 cm) so
      that the far finger and the palm clear it; the slot is 5.5 cm wide, with room for the card's
      front corner to swing down before it reaches the backstop.
    - The card's friction is 1.2 in this task (1.2 x 0.5 table acts as 0.6): with 0.25 the tipping
      card slides off the table's edge and dives into the slot front first, its lower edge ending at
      the backstop; with 2.0 it sticks to the opening fingers on release (seed 4 was carried away).
    - The card is 1.3 cm thick, not 1 cm (the push skill's fingertips, 8 mm above the table, slide
      over a 1 cm card).
    - The push sub-goal is the card standing upright against the table's face (:func:`push_subgoal`);
      the push controls only where the card crosses the edge and its heading, the slot does the rest.
"""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.benchmarks import BenchmarkTask, register, scene_name
from adaptpnp.benchmarks.common import default_cameras, default_robot, jitter, target_pad
from adaptpnp.benchmarks.wall import CARD_SIZE, card, flat_target
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.observation import SceneDescription
from adaptpnp.contracts.plan import PlanSkeleton, PlanStep, Primitive
from adaptpnp.contracts.scene import FixtureSpec, SceneSpec, Shape, TableSpec
from adaptpnp.geometry import matrix_to_quat, quat_from_axis_angle, quat_from_euler, quat_multiply

TABLE_EDGE_X = 0.62
TABLE_THICKNESS_M = 0.10
#: The slot: width from the table's face to the backstop, floor depth below the table top at the table's face,
#: length along the edge; the floor rises toward the backstop at FLOOR_SLOPE_RAD and is slippery.
SLOT_WIDTH_M = 0.055
SLOT_DEPTH_M = 0.045
SLOT_LENGTH_M = 0.30
FLOOR_SLOPE_RAD = math.radians(14.0)
FLOOR_THICKNESS_M = 0.006
SLOT_FRICTION = 0.05
BACKSTOP_THICKNESS_M = 0.03
BACKSTOP_ABOVE_TABLE_M = 0.01
#: The card's friction in this task (1.2 x 0.5 table acts as 0.6: it pivots on the edge instead of sliding off it).
SLOT_CARD_FRICTION = 1.2
#: How far the settled card leans back from vertical onto the table's edge (it stands upright: 0).
LEAN_RAD = 0.0

INITIAL_CENTER = (0.47, 0.0)
INITIAL_YAW = math.pi / 2
TARGET_CENTER = (0.40, 0.26)

#: Orientation of the card standing in the slot: long side along world y, width vertical, thickness along x.
STANDING_ORIENTATION = matrix_to_quat(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))


def table() -> TableSpec:
    """The shortened table whose far edge is at ``TABLE_EDGE_X``."""
    return TableSpec(
        center=(TABLE_EDGE_X / 2, 0.0), size=(TABLE_EDGE_X, 1.2), height=0.0, thickness=TABLE_THICKNESS_M, friction=0.5
    )


def fixtures() -> list[FixtureSpec]:
    """The slot past the table edge: its floor (sloping down toward the table's face) and its low backstop."""
    bottom = -TABLE_THICKNESS_M
    a = FLOOR_SLOPE_RAD  # > 0: the floor rises from the table face toward the backstop
    h = FLOOR_THICKNESS_M
    normal = np.array([-math.sin(a), 0.0, math.cos(a)])
    along = np.array([math.cos(a), 0.0, math.sin(a)])
    # top face from the table face at -depth, rising at the slope, running 1 cm into the backstop; the plate's
    # lower corner at the table face must stay clear of the table (the scene validator checks it)
    x0 = TABLE_EDGE_X + 1e-4 + max(0.0, -h * math.sin(a))
    start = np.array([x0, 0.0, -SLOT_DEPTH_M])
    length = (SLOT_WIDTH_M + 0.01 - (x0 - TABLE_EDGE_X)) / math.cos(a)
    mid = start + along * length / 2 - normal * h / 2
    floor = FixtureSpec(
        name="slot_floor",
        shape=Shape.box,
        size=(length, SLOT_LENGTH_M, h),
        friction=SLOT_FRICTION,
        color=(0.4, 0.4, 0.45, 1.0),
        pose=Pose(position=(float(mid[0]), 0.0, float(mid[2])), orientation=quat_from_euler(0.0, -a, 0.0)),
    )
    top = BACKSTOP_ABOVE_TABLE_M
    backstop = FixtureSpec(
        name="slot",
        shape=Shape.box,
        size=(BACKSTOP_THICKNESS_M, SLOT_LENGTH_M, top - bottom),
        friction=SLOT_FRICTION,
        color=(0.5, 0.5, 0.55, 1.0),
        pose=Pose(
            position=(TABLE_EDGE_X + SLOT_WIDTH_M + BACKSTOP_THICKNESS_M / 2, 0.0, (top + bottom) / 2),
        ),
    )
    return [floor, backstop]


def make_scene(seed: int) -> SceneSpec:
    """The Slot scene for a seed."""
    rng = np.random.default_rng([seed, 0x5107])
    x, y, yaw = jitter(rng, INITIAL_CENTER, INITIAL_YAW)
    return SceneSpec(
        name=scene_name("slot", seed),
        kind="extrinsic_dexterity",
        robot=default_robot(),
        table=table(),
        fixtures=[*fixtures(), target_pad(TARGET_CENTER)],
        objects=[card(x, y, yaw, friction=SLOT_CARD_FRICTION)],
        **default_cameras(table()),
        target=flat_target(rng, TARGET_CENTER, on_pad=True),
    )


def floor_z(x: float) -> float:
    """World z of the slot floor's top face at world x (it rises from the table face toward the backstop)."""
    return -SLOT_DEPTH_M + (x - TABLE_EDGE_X) * math.tan(FLOOR_SLOPE_RAD)


def push_subgoal(y: float = 0.0, lean: float = LEAN_RAD) -> Pose:
    """The configuration the card settles in: standing in the slot, leaning back ``lean`` on the table edge.

    The card's long side runs along the slot (world y), its width vertical (or, with ``lean``, its top leaning
    toward the robot, -x, one face on the table's edge), its lower edge on the slot floor.
    """
    _, width, t = CARD_SIZE
    u = np.array([-math.sin(lean), 0.0, math.cos(lean)])  # up along the card's width
    n = np.array([math.cos(lean), 0.0, math.sin(lean)])  # the face away from the table edge
    edge = np.array([TABLE_EDGE_X, y, 0.0])

    def gap(s_: float) -> float:
        low = [edge + (s_ - width / 2) * u, edge + t * n + (s_ - width / 2) * u]
        return min(float(c[2]) - floor_z(float(c[0])) for c in low)

    lo, hi = -width / 2, width / 2  # centre this far up the card's face from the edge contact
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if gap(mid) > 0 else (mid, hi)
    c = edge + (t / 2) * n + hi * u
    q = quat_multiply(quat_from_axis_angle((0.0, 1.0, 0.0), -lean), STANDING_ORIENTATION)
    return Pose(position=(float(c[0]), float(c[1]), float(c[2])), orientation=q)


def oracle_plan(description: SceneDescription) -> PlanSkeleton:
    """Known-correct plan: tip the card into the slot, grasp its top edge, carry it to the target, release."""
    obj = description.target_object
    return PlanSkeleton(
        steps=[
            PlanStep(primitive=Primitive.push, object=obj, params={"place": "slot"}),
            PlanStep(primitive=Primitive.grasp, object=obj),
            PlanStep(primitive=Primitive.moveto, object=obj, params={"place": "target"}),
            PlanStep(primitive=Primitive.release),
        ],
        reasoning=(
            f"The {obj} lies flat and is too thin to pinch off the table and too wide to grasp from above. "
            "Pushing it over the table edge tips it into the slot, where it stands against the table with its top "
            "edge exposed; grasp that edge from above, carry the card to the target and release it."
        ),
    )


TASK = register(
    BenchmarkTask(
        name="slot",
        kind="extrinsic_dexterity",
        description="Tip a thin card into a slot past the table edge so it stands up, grasp it from the top, place it.",
        instruction="Pick up the blue card and put it on the translucent target pose.",
        make_scene=make_scene,
        oracle_plan=oracle_plan,
    )
)
