"""Wall: a thin card lying flat is pushed into a wall whose foot carries a chamfer strip, so it rides up and tilts.

Description
    A 0.12 x 0.08 x 0.013 m card (50 g) lies flat on the table in front of a 10 cm tall wall that
    faces the robot (its face at x = 0.66 m). Lying flat, the card is too wide for the 8 cm
    aperture from above and too thin to pinch off the table, so a direct grasp finds nothing
    (``no_grasp_found``). A 45-degree chamfer strip 2 cm tall sits at the wall's foot: pushed
    along its long axis into the wall, the card's front edge rides up the chamfer and the card
    tilts up against the wall, lifting its front end off the table. Oracle plan:
    ``push(card, place="wall")``, ``grasp(card)``, ``moveto(card, place="target")``, ``release()``.

Randomisation (per seed, uniform)
    Card centre (0.47, 0.00) m +- 5 cm in x and y, heading 0 +- 30 degrees (long axis toward the
    wall); target centre (0.42, 0.22) m +- 5 cm, heading +- 30 degrees, lying flat on the table.

Success condition
    Card centre within 3 cm of the target centre and geodesic orientation error under 10 degrees,
    minimised over the card's symmetries.

Deviation from the paper
    - The paper's Wall scene is an IsaacSim asset; this one is built from static boxes: the wall,
      and the chamfer as a thin (2 mm) box rotated 45 degrees about the wall's axis, its foot flush
      with the table (a bare wall jams the card at random; the chamfer makes the ride-up reliable,
      as a feasibility study in this simulator found).
    - The card is 1.3 cm thick, not 1 cm: the push skill's pusher (closed fingertips 8 mm above the
      table) slides over a 1 cm card without moving it; 1.3 cm is pushed reliably.
    - Measured with the current push skill, whose fall check reports ``object_fell`` once a card
      tilts more than 25 degrees, the ride-up stops at the chamfer (about 10 degrees of tilt, the
      front end about 3 cm up); the steeper lean a side grasp needs requires that check to allow a
      tilted sub-goal (see the issue-3 report).
"""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.benchmarks import BenchmarkTask, register
from adaptpnp.benchmarks.common import default_camera, default_robot, default_table, jitter
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.observation import SceneDescription
from adaptpnp.contracts.plan import PlanSkeleton, PlanStep, Primitive
from adaptpnp.contracts.scene import (
    PENETRATION_TOLERANCE_M,
    FixtureSpec,
    ObjectSpec,
    SceneSpec,
    Shape,
    TargetSpec,
    Tolerances,
)
from adaptpnp.geometry import box_corners, quat_from_euler, quat_from_yaw

#: The thin card of the extrinsic-dexterity tasks (length, width, thickness), metres.
CARD_SIZE = (0.12, 0.08, 0.013)
CARD_MASS_KG = 0.05
CARD_FRICTION = 0.5
CARD_COLOR = (0.2, 0.45, 0.85, 1.0)

#: World x of the wall's face (it faces the robot, -x), metres; its height and thickness.
WALL_FACE_X = 0.66
WALL_HEIGHT_M = 0.10
WALL_THICKNESS_M = 0.04
WALL_LENGTH_M = 0.30
#: Low wall friction lets the card's front edge slide up instead of sticking.
WALL_FRICTION = 0.2
#: Chamfer strip at the wall's foot: height it reaches on the wall, slope and plate thickness.
CHAMFER_HEIGHT_M = 0.03
#: The chamfer holds the ridden-up card by friction (it would slide back down a slippery one).
CHAMFER_FRICTION = 1.2
CHAMFER_ANGLE_RAD = math.radians(45.0)
PLATE_THICKNESS_M = 0.002

INITIAL_CENTER = (0.47, 0.0)
TARGET_CENTER = (0.42, 0.22)


def card(x: float, y: float, yaw: float, *, name: str = "card") -> ObjectSpec:
    """The thin card lying flat at (x, y) with heading ``yaw``."""
    return ObjectSpec(
        name=name,
        shape=Shape.box,
        size=CARD_SIZE,
        mass=CARD_MASS_KG,
        friction=CARD_FRICTION,
        color=CARD_COLOR,
        pose=Pose(position=(x, y, CARD_SIZE[2] / 2), orientation=quat_from_yaw(yaw)),
    )


def flat_target(rng: np.random.Generator, center: tuple[float, float]) -> TargetSpec:
    """A randomised flat target pose for the card (the paper's +-5 cm, +-30 degrees)."""
    tx, ty, tyaw = jitter(rng, center)
    return TargetSpec(
        object="card",
        pose=Pose(position=(tx, ty, CARD_SIZE[2] / 2), orientation=quat_from_yaw(tyaw)),
        tolerances=Tolerances(position_m=0.03, orientation_deg=10.0),
    )


def sloped_plate(
    name: str,
    *,
    foot_x: float,
    rise_m: float,
    angle: float,
    width_m: float,
    y: float = 0.0,
    thickness: float = PLATE_THICKNESS_M,
    friction: float = 0.5,
    color: tuple[float, float, float, float] = (0.55, 0.55, 0.6, 1.0),
    table_top: float = 0.0,
) -> FixtureSpec:
    """A thin box rotated about world y whose top face rises toward +x at ``angle`` from ``foot_x``.

    The plate is lowered until its lowest corner is just inside the scene validator's tolerance
    below the table top, so its upper face starts flush with the table (no step for the card to jam on).
    """
    length = rise_m / math.sin(angle)
    run = rise_m / math.tan(angle)
    normal = np.array([-math.sin(angle), 0.0, math.cos(angle)])
    mid = np.array([foot_x + run / 2, y, table_top + rise_m / 2]) - normal * thickness / 2
    q = quat_from_euler(0.0, -angle, 0.0)
    corners = box_corners(tuple(mid), q, (length, width_m, thickness))
    mid[2] += table_top - 0.75 * PENETRATION_TOLERANCE_M - float(corners[:, 2].min())
    return FixtureSpec(
        name=name,
        shape=Shape.box,
        size=(length, width_m, thickness),
        friction=friction,
        color=color,
        pose=Pose(position=(float(mid[0]), float(mid[1]), float(mid[2])), orientation=q),
    )


def leaning_pose(foot_x: float, contact_x: float, contact_z: float, y: float) -> Pose:
    """Pose of the card resting with its back edge on the table and its front end at (contact_x, contact_z).

    ``foot_x`` is unused by the geometry but documents where the ride-up starts; the card's long
    axis points along +x and tilts up by the angle its length makes between the two supports.
    """
    del foot_x
    length, _, thick = CARD_SIZE
    tilt = math.asin(min(1.0, max(0.0, contact_z / length)))
    back_x = contact_x - length * math.cos(tilt)
    cx = back_x + (length / 2) * math.cos(tilt) - (thick / 2) * math.sin(tilt)
    cz = (length / 2) * math.sin(tilt) + (thick / 2) * math.cos(tilt)
    return Pose(position=(cx, y, cz), orientation=quat_from_euler(0.0, -tilt, 0.0))


def make_scene(seed: int) -> SceneSpec:
    """The Wall scene for a seed."""
    rng = np.random.default_rng([seed, 0x3A11])
    x, y, yaw = jitter(rng, INITIAL_CENTER)
    wall = FixtureSpec(
        name="wall",
        shape=Shape.box,
        size=(WALL_THICKNESS_M, WALL_LENGTH_M, WALL_HEIGHT_M),
        friction=WALL_FRICTION,
        color=(0.5, 0.5, 0.55, 1.0),
        pose=Pose(position=(WALL_FACE_X + WALL_THICKNESS_M / 2, 0.0, WALL_HEIGHT_M / 2)),
    )
    chamfer = sloped_plate(
        "chamfer",
        foot_x=WALL_FACE_X - CHAMFER_HEIGHT_M / math.tan(CHAMFER_ANGLE_RAD),
        rise_m=CHAMFER_HEIGHT_M,
        angle=CHAMFER_ANGLE_RAD,
        width_m=WALL_LENGTH_M,
        friction=CHAMFER_FRICTION,
    )
    return SceneSpec(
        name=f"wall-{seed}",
        kind="extrinsic_dexterity",
        robot=default_robot(),
        table=default_table(),
        fixtures=[wall, chamfer],
        objects=[card(x, y, yaw)],
        camera=default_camera(),
        target=flat_target(rng, TARGET_CENTER),
    )


def push_subgoal(y: float) -> Pose:
    """The configuration the push aims at: the card ridden up the chamfer, its front edge at the wall's foot."""
    return leaning_pose(WALL_FACE_X - 0.02, WALL_FACE_X - 0.002, CHAMFER_HEIGHT_M, y)


def oracle_plan(description: SceneDescription) -> PlanSkeleton:
    """Known-correct plan: ride the card up the wall's chamfer, then pick it and place it on the target."""
    obj = description.target_object
    return PlanSkeleton(
        steps=[
            PlanStep(primitive=Primitive.push, object=obj, params={"place": "wall"}),
            PlanStep(primitive=Primitive.grasp, object=obj),
            PlanStep(primitive=Primitive.moveto, object=obj, params={"place": "target"}),
            PlanStep(primitive=Primitive.release),
        ],
        reasoning=(
            f"The {obj} lies flat and is too thin to pinch off the table and too wide to grasp from above. "
            "Pushing it into the wall makes it ride up the chamfer at the wall's foot and tilt, lifting an edge "
            "off the table that the gripper can take; then carry it to the target and release it."
        ),
    )


TASK = register(
    BenchmarkTask(
        name="wall",
        kind="extrinsic_dexterity",
        description="Tilt a thin card up against a wall (chamfered foot) so it can be grasped, then place it.",
        instruction="Pick up the blue card and put it on the translucent target pose.",
        make_scene=make_scene,
    )
)

__all__ = [
    "CARD_SIZE",
    "card",
    "flat_target",
    "leaning_pose",
    "make_scene",
    "oracle_plan",
    "push_subgoal",
    "sloped_plate",
]
