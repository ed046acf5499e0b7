"""Slope: a thin card lying flat is pushed up a ramp until its front end overhangs the ramp's top edge.

Description
    A 0.12 x 0.08 x 0.013 m card (50 g) lies flat on the table in front of a 35-degree ramp 6.5 cm
    tall that rises toward +y from its foot at y = 0.06 m. Lying flat, the card is too wide for the
    8 cm aperture from above and too thin to pinch off the table (``no_grasp_found``). Pushed along
    its long axis, the card's front edge rides up the ramp, the card comes to lie on it and is pushed
    on up the incline until its low edge is 2.5 cm above the table: its front end then overhangs the
    ramp's top edge by about 5 cm, about 9 cm above the table, and the grasp planner finds an angled
    pinch across the thickness coming down along the card onto that end. Oracle plan:
    ``push(card, place="ramp")``, ``grasp(card)``, ``moveto(card, place="target")``, ``release()``.

Randomisation (per seed, uniform)
    Card centre (0.45, -0.08) m +- 5 cm in x and y, heading 90 +- 30 degrees (long axis toward the
    ramp); target centre (0.42, -0.30) m +- 5 cm, heading +- 30 degrees, lying flat on the target pad.

Success condition
    Card centre within 3 cm of the target centre and geodesic orientation error under 10 degrees,
    minimised over the card's symmetries.

Deviation from the paper
    - The target lies on an 18 x 18 cm pad 2 cm tall (``common.target_pad``), not on the table: without it a
      single push along the table to a flat target solved the task (measured with the offline planner),
      so the grasp was not needed; the card (1.3-1.5 cm thick) is blocked by the pad's step.
    - The ramp is a static thin box (2 mm) rotated 35 degrees, lowered so its upper face starts flush
      with the table (the scene validator allows 2 mm of penetration); the feasibility study's range
      is 25-35 degrees, at least 5 cm tall. Nothing is under the plate, so the gripper's palm may
      pass below its top edge.
    - The card is pushed onto and up the ramp, not 8-10 cm onto it with its back on the table: that
      leaves the raised end about 5 cm up, where no grasp's palm clears the table.
    - The ramp rises toward +y and the card is pushed across the arm's front, so that the push's
      pre-contact point and the grasp above the card's raised end are within the arm's reach.
    - The card's friction is 1.2 in this task and the ramp's 0.65 (acting as 0.78, above tan 35 =
      0.70, so the card stays on the ramp; with more the card's front edge jams at the ramp's foot).
    - The card is 1.3 cm thick, not 1 cm (the push skill's fingertips, 8 mm above the table, slide
      over a 1 cm card).
"""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.benchmarks import BenchmarkTask, register, scene_name
from adaptpnp.benchmarks.common import default_cameras, default_robot, default_table, jitter, target_pad
from adaptpnp.benchmarks.wall import CARD_SIZE, card, flat_target, sloped_plate
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.observation import SceneDescription
from adaptpnp.contracts.plan import PlanSkeleton, PlanStep, Primitive
from adaptpnp.contracts.scene import SceneSpec
from adaptpnp.geometry import quat_from_euler, quat_from_yaw, quat_multiply

#: The ramp rises toward +y: world y of its foot, world x of its mid-line, angle, height, width, friction.
RAMP_FOOT_Y = 0.06
RAMP_X = 0.45
RAMP_ANGLE_RAD = math.radians(35.0)
RAMP_HEIGHT_M = 0.065
RAMP_WIDTH_M = 0.30
RAMP_FRICTION = 0.65
RAMP_HEADING_RAD = math.pi / 2
#: The card's friction in this task (1.2 x 0.65 acts as 0.78 on the ramp, above tan 35 = 0.70, so it stays put).
SLOPE_CARD_FRICTION = 1.2
#: Height of the card's low edge on the ramp in the pushed configuration, metres.
LOW_EDGE_Z_M = 0.025

INITIAL_CENTER = (0.45, -0.08)
TARGET_CENTER = (0.42, -0.30)
#: The target pad is narrower here (18 cm) so that it clears the card's start area.
PAD_SIDE_SLOPE_M = 0.18


def ramp() -> object:
    """The ramp: a thin plate rising at 35 degrees toward +y, its foot flush with the table."""
    return sloped_plate(
        "ramp",
        foot_x=RAMP_FOOT_Y,
        rise_m=RAMP_HEIGHT_M,
        angle=RAMP_ANGLE_RAD,
        width_m=RAMP_WIDTH_M,
        y=-RAMP_X,
        friction=RAMP_FRICTION,
        color=(0.45, 0.6, 0.45, 1.0),
        heading=RAMP_HEADING_RAD,
    )


def make_scene(seed: int) -> SceneSpec:
    """The Slope scene for a seed."""
    rng = np.random.default_rng([seed, 0x5109E])
    x, y, yaw = jitter(rng, INITIAL_CENTER, RAMP_HEADING_RAD)
    return SceneSpec(
        name=scene_name("slope", seed),
        kind="extrinsic_dexterity",
        robot=default_robot(),
        table=default_table(),
        fixtures=[ramp(), target_pad(TARGET_CENTER, side=PAD_SIDE_SLOPE_M)],
        objects=[card(x, y, yaw, friction=SLOPE_CARD_FRICTION)],
        **default_cameras(default_table()),
        target=flat_target(rng, TARGET_CENTER, on_pad=True),
    )


def push_subgoal(x: float = RAMP_X, low_edge_z: float = LOW_EDGE_Z_M) -> Pose:
    """The configuration the push aims at: the card lying on the ramp, its low edge ``low_edge_z`` up.

    ``x`` is the card's own position across the ramp (the ramp spans it), so the push goes straight up
    the ramp. The card's top end then overhangs the ramp's top edge by about 5 cm, 9 cm above the table.
    """
    length, _, thick = CARD_SIZE
    t = RAMP_ANGLE_RAD
    y_low = RAMP_FOOT_Y + low_edge_z / math.tan(t)
    cy = y_low + (length / 2) * math.cos(t) - (thick / 2) * math.sin(t)
    cz = low_edge_z + (length / 2) * math.sin(t) + (thick / 2) * math.cos(t)
    q = quat_multiply(quat_from_yaw(RAMP_HEADING_RAD), quat_from_euler(0.0, -t, 0.0))
    return Pose(position=(x, cy, cz), orientation=q)


def oracle_plan(description: SceneDescription) -> PlanSkeleton:
    """Known-correct plan: push the card part-way up the ramp, then pick it by its raised end and place it."""
    obj = description.target_object
    return PlanSkeleton(
        steps=[
            PlanStep(primitive=Primitive.push, object=obj, params={"place": "ramp"}),
            PlanStep(primitive=Primitive.grasp, object=obj),
            PlanStep(primitive=Primitive.moveto, object=obj, params={"place": "target"}),
            PlanStep(primitive=Primitive.release),
        ],
        reasoning=(
            f"The {obj} lies flat and is too thin to pinch off the table and too wide to grasp from above. "
            "Pushing it part-way up the ramp tilts it and lifts one end off the table, leaving a gap for a side "
            "grasp; then carry it to the target and release it."
        ),
    )


TASK = register(
    BenchmarkTask(
        name="slope",
        kind="extrinsic_dexterity",
        description="Push a thin card part-way up a ramp so it tilts and can be grasped, then place it.",
        instruction="Pick up the blue card and put it on the translucent target pose.",
        make_scene=make_scene,
        oracle_plan=oracle_plan,
    )
)
