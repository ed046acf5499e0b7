"""Slot: a thin card lying flat is pushed over the table's edge so it tips into a slot and stands up in it.

Description
    A 0.12 x 0.08 x 0.013 m card (50 g) lies flat on a table whose far edge is at x = 0.62 m. Past
    the edge a vertical slot 4.5 cm wide and 6 cm deep runs along the edge, closed on the far side
    by a backstop that rises 5 cm above the table. Lying flat, the card is too wide for the 8 cm
    aperture from above and too thin to pinch off the table (``no_grasp_found``). Pushed across its
    width over the edge, the card tips into the slot once its centre passes the edge and ends
    standing in it, its long side horizontal along the slot and its top edge out of the slot,
    to be grasped from the top. Oracle plan: ``push(card, place="slot")``, ``grasp(card)``,
    ``moveto(card, place="target")``, ``release()``.

Randomisation (per seed, uniform)
    Card centre (0.47, 0.00) m +- 5 cm in x and y, heading 90 +- 30 degrees (long side along the
    edge); target centre (0.40, 0.22) m +- 5 cm, heading +- 30 degrees, lying flat on the table.

Success condition
    Card centre within 3 cm of the target centre and geodesic orientation error under 10 degrees,
    minimised over the card's symmetries.

Deviation from the paper
    - The table is 0.62 m deep (x from 0 to 0.62 m) and 10 cm thick so that its far edge, and the
      slot past it, are within the arm's reach. The slot is built from static boxes beyond the
      edge: a floor 6 cm below the table top and a backstop from below the floor to 5 cm above
      the top. A narrow slot whose far side is flush with the table is bridged by the card (a
      feasibility study in this simulator found the same for a horizontal groove), and a far side
      lower than the table lets the tipping card swing out over it; the raised backstop catches it.
    - The slot is 4.5 cm wide for a 1.3 cm card, wider than the card's half width, so the card
      leaves the table before its front reaches the backstop (a 4 cm slot jams it flat against the
      backstop). Measured on seeds 0-9 the card ends in the slot every time, standing upright
      against the backstop (7/10) or leaning back on the table's edge about 25-30 degrees from
      vertical (3/10), its top edge 1.6-2.0 cm above the table top. That is too little for the
      grasp planner's gripper (it reports the fingers in the table or the backstop); a graspable
      version needs the card's top well above the backstop (see the issue-3 report).
    - The card is 1.3 cm thick, not 1 cm (the push skill's fingertips, 8 mm above the table, slide
      over a 1 cm card).
"""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.benchmarks import BenchmarkTask, register
from adaptpnp.benchmarks.common import default_camera, default_robot, jitter
from adaptpnp.benchmarks.wall import CARD_SIZE, card, flat_target
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.observation import SceneDescription
from adaptpnp.contracts.plan import PlanSkeleton, PlanStep, Primitive
from adaptpnp.contracts.scene import FixtureSpec, SceneSpec, Shape, TableSpec
from adaptpnp.geometry import matrix_to_quat

TABLE_EDGE_X = 0.62
TABLE_THICKNESS_M = 0.10
SLOT_WIDTH_M = 0.045
SLOT_DEPTH_M = 0.06
SLOT_LENGTH_M = 0.30
BACKSTOP_THICKNESS_M = 0.03
BACKSTOP_ABOVE_TABLE_M = 0.05
SLOT_FRICTION = 0.5

INITIAL_CENTER = (0.47, 0.0)
TARGET_CENTER = (0.40, 0.22)

#: Orientation of the card standing in the slot: long side along world y, width vertical, thickness along x.
STANDING_ORIENTATION = matrix_to_quat(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))


def table() -> TableSpec:
    """The shortened table whose far edge is at ``TABLE_EDGE_X``."""
    return TableSpec(
        center=(TABLE_EDGE_X / 2, 0.0), size=(TABLE_EDGE_X, 1.2), height=0.0, thickness=TABLE_THICKNESS_M, friction=0.5
    )


def fixtures() -> list[FixtureSpec]:
    """The slot past the table edge: its floor and its backstop."""
    bottom = -TABLE_THICKNESS_M
    floor_top = -SLOT_DEPTH_M
    floor = FixtureSpec(
        name="slot_floor",
        shape=Shape.box,
        size=(SLOT_WIDTH_M, SLOT_LENGTH_M, floor_top - bottom),
        friction=SLOT_FRICTION,
        color=(0.4, 0.4, 0.45, 1.0),
        pose=Pose(position=(TABLE_EDGE_X + SLOT_WIDTH_M / 2, 0.0, (floor_top + bottom) / 2)),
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
    x, y, yaw = jitter(rng, INITIAL_CENTER, math.pi / 2)
    return SceneSpec(
        name=f"slot-{seed}",
        kind="extrinsic_dexterity",
        robot=default_robot(),
        table=table(),
        fixtures=fixtures(),
        objects=[card(x, y, yaw)],
        camera=default_camera(),
        target=flat_target(rng, TARGET_CENTER),
    )


def push_subgoal(y: float = 0.0) -> Pose:
    """The configuration the push aims at: the card standing in the slot (centre over the slot, top out of it)."""
    z = -SLOT_DEPTH_M + CARD_SIZE[1] / 2
    return Pose(position=(TABLE_EDGE_X + 0.5 * SLOT_WIDTH_M, y, z), orientation=STANDING_ORIENTATION)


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
            "Pushing it over the table edge tips it into the slot, where it stands with its top edge exposed; "
            "grasp that edge from above, carry the card to the target and release it."
        ),
    )


TASK = register(
    BenchmarkTask(
        name="slot",
        kind="extrinsic_dexterity",
        description="Tip a thin card into a slot past the table edge so it stands up, grasp it from the top, place it.",
        instruction="Pick up the blue card and put it on the translucent target pose.",
        make_scene=make_scene,
    )
)
