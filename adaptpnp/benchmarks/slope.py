"""Slope: a thin card lying flat is pushed part-way up a ramp so it tilts and leaves a gap under its raised end.

Description
    A 0.12 x 0.08 x 0.013 m card (50 g) lies flat on the table in front of a 30-degree ramp 6 cm
    tall (its foot at x = 0.60 m). Lying flat, the card is too wide for the 8 cm aperture from
    above and too thin to pinch off the table (``no_grasp_found``). Pushed along its long axis
    8-10 cm onto the ramp, the card's front end rides up while its back edge stays on the table:
    the card tilts and its raised end leaves a gap above the table for a side grasp. Oracle plan:
    ``push(card, place="ramp")``, ``grasp(card)``, ``moveto(card, place="target")``, ``release()``.

Randomisation (per seed, uniform)
    Card centre (0.45, 0.00) m +- 5 cm in x and y, heading 0 +- 30 degrees (long axis toward the
    ramp); target centre (0.42, 0.22) m +- 5 cm, heading +- 30 degrees, lying flat on the table.

Success condition
    Card centre within 3 cm of the target centre and geodesic orientation error under 10 degrees,
    minimised over the card's symmetries.

Deviation from the paper
    - The ramp is a static thin box (2 mm) rotated 30 degrees about the world y axis, lowered so its
      upper face starts flush with the table (the scene validator allows 2 mm of penetration), as a
      feasibility study in this simulator recommended (25-35 degrees, at least 5 cm tall).
    - The card is 1.3 cm thick, not 1 cm (the push skill's fingertips, 8 mm above the table, slide
      over a 1 cm card).
    - The ramp's friction is 1.2 (1.2 x 0.5 acts as 0.6): on a slipperier ramp the card slides back
      down to the table whenever the pusher retracts.
    - Measured with the current skills the card stops tilted about 19 degrees, its front end about
      5 cm up; the gap under it is the wedge between card and table at the ramp's foot (about 1.5 cm).
      A 5 cm wide ramp (card overhanging it on both sides) was tried: offset cards caught its side
      faces and jammed (9/10), so the ramp spans the card's whole approach.
"""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.benchmarks import BenchmarkTask, register
from adaptpnp.benchmarks.common import default_camera, default_robot, default_table, jitter
from adaptpnp.benchmarks.wall import card, flat_target, leaning_pose, sloped_plate
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.observation import SceneDescription
from adaptpnp.contracts.plan import PlanSkeleton, PlanStep, Primitive
from adaptpnp.contracts.scene import SceneSpec

RAMP_FOOT_X = 0.60
RAMP_ANGLE_RAD = math.radians(30.0)
RAMP_HEIGHT_M = 0.06
RAMP_WIDTH_M = 0.30
RAMP_FRICTION = 1.2
#: World y of the ramp's mid-line.
RAMP_Y = 0.0
#: How far up the ramp (along its surface) the push drives the card's front edge, metres.
PUSH_ONTO_RAMP_M = 0.09

INITIAL_CENTER = (0.45, 0.0)
TARGET_CENTER = (0.42, 0.22)


def make_scene(seed: int) -> SceneSpec:
    """The Slope scene for a seed."""
    rng = np.random.default_rng([seed, 0x5109E])
    x, y, yaw = jitter(rng, INITIAL_CENTER)
    ramp = sloped_plate(
        "ramp",
        foot_x=RAMP_FOOT_X,
        rise_m=RAMP_HEIGHT_M,
        angle=RAMP_ANGLE_RAD,
        width_m=RAMP_WIDTH_M,
        y=RAMP_Y,
        friction=RAMP_FRICTION,
        color=(0.45, 0.6, 0.45, 1.0),
    )
    return SceneSpec(
        name=f"slope-{seed}",
        kind="extrinsic_dexterity",
        robot=default_robot(),
        table=default_table(),
        fixtures=[ramp],
        objects=[card(x, y, yaw)],
        camera=default_camera(),
        target=flat_target(rng, TARGET_CENTER),
    )


def push_subgoal(y: float = RAMP_Y, onto_m: float = PUSH_ONTO_RAMP_M) -> Pose:
    """The configuration the push aims at: the card's front edge ``onto_m`` up the ramp, its back on the table.

    ``y`` is the card's own lateral position (the ramp spans it), so the push goes straight up the ramp.
    """
    cx = RAMP_FOOT_X + onto_m * math.cos(RAMP_ANGLE_RAD)
    cz = onto_m * math.sin(RAMP_ANGLE_RAD)
    return leaning_pose(RAMP_FOOT_X, cx, cz, y)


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
    )
)
