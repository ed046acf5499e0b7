"""Wall: a thin card lying flat is pushed into a low wall with a chamfered face, so it leans up on the wall.

Description
    A 0.12 x 0.08 x 0.013 m card (50 g) lies flat on the table in front of a 5 cm tall, 1.5 cm thick
    wall that runs along world x (its face toward the robot's side, -y, at y = 0.17 m). Lying flat,
    the card is too wide for the 8 cm aperture from above and too thin to pinch off the table, so a
    direct grasp finds nothing (``no_grasp_found``). The wall's face is chamfered over its full height
    by a slippery plate rising at 60 degrees: pushed along its long axis into the wall, the card's
    front edge slides up the chamfer and over the wall's top edge, and the card ends leaning on the
    wall's face at 45-60 degrees, its low edge on the table at the chamfer's foot and its top end
    about 5 cm above the wall. The grasp planner then finds an angled pinch across the card's
    thickness, coming down along the card onto its top end. Oracle plan: ``push(card, place="wall")``,
    ``grasp(card)``, ``moveto(card, place="target")``, ``release()``.

Randomisation (per seed, uniform)
    Card centre (0.45, 0.00) m +- 5 cm in x and y, heading 90 +- 30 degrees (long axis toward the
    wall); target centre (0.42, -0.27) m +- 5 cm, heading +- 30 degrees, lying flat on the target pad.

Success condition
    Card centre within 3 cm of the target centre and geodesic orientation error under 10 degrees,
    minimised over the card's symmetries.

Deviation from the paper
    - The target lies on a 20 x 20 cm pad 2 cm tall (``common.target_pad``), not on the table: without it a
      single push along the table to a flat target solved the task (measured with the offline planner),
      so the grasp was not needed; the card (1.3-1.5 cm thick) is blocked by the pad's step.
    - The paper's Wall scene is an IsaacSim asset; this one is built from static boxes: the wall,
      and a thin (2 mm) plate rotated to 60 degrees covering its whole face, its foot flush with the
      table (a bare wall jams the flat card at random, and a short 45-degree chamfer strip with a
      10 cm wall stops the card at about 10 degrees of tilt, where no grasp clears the table).
    - The wall is low (5 cm) so that the leaning card's top end stands well clear of it: the
      gripper's palm (21 cm along the closing axis) must pass beyond the wall's top edge.
    - The wall runs along world x and the card is pushed toward +y, so that both the pre-push
      contact behind the card (about 0.45 m from the base) and the grasp above the card's top end
      (about 0.5 m) are comfortably within the arm's reach; with the wall across x at x >= 0.58 m the
      grasp skill's approach point high above the pre-grasp pose has no IK solution, and a card
      nearer the base puts the push's pre-contact point inside the arm's folded workspace.
    - The card's friction is 1.2 in this task (1.2 x 0.5 table acts as 0.6): with the table's 0.25
      the leaning card slides back down to the table (at 60 degrees it needs about 0.5).
    - The card is 1.3 cm thick, not 1 cm: the push skill's pusher (closed fingertips 8 mm above the
      table) slides over a 1 cm card without moving it; 1.3 cm is pushed reliably.
    - The push sub-goal is the card lying on the chamfer; its tilt comes from the wall, so the push
      skill controls only the card's centre along the push heading and its heading (see
      ``services/executor/skills/push.py``, tilted goals).
"""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.benchmarks import BenchmarkTask, register, scene_name
from adaptpnp.benchmarks.common import PAD_HEIGHT_M, default_cameras, default_robot, default_table, jitter, target_pad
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
from adaptpnp.geometry import box_corners, quat_from_euler, quat_from_yaw, quat_multiply

#: The thin card of the extrinsic-dexterity tasks (length, width, thickness), metres.
CARD_SIZE = (0.12, 0.08, 0.013)
CARD_MASS_KG = 0.05
CARD_FRICTION = 0.5
CARD_COLOR = (0.2, 0.45, 0.85, 1.0)

#: The wall faces the robot's side (-y): world y of its face, world x of its mid-line; height, thickness, length.
WALL_FACE_Y = 0.17
WALL_X = 0.45
WALL_HEIGHT_M = 0.05
WALL_THICKNESS_M = 0.015
WALL_LENGTH_M = 0.30
WALL_FRICTION = 0.2
#: The wall's face is chamfered over its full height: a plate rising at 60 degrees from its foot to its top edge.
#: It is slippery, so the card's front edge slides up it and over the top edge.
CHAMFER_HEIGHT_M = WALL_HEIGHT_M
CHAMFER_FRICTION = 0.2
CHAMFER_ANGLE_RAD = math.radians(60.0)
PLATE_THICKNESS_M = 0.002
#: The card's friction in this task: 1.2 on the 0.5 table acts as 0.6, enough to hold it leaning at 60 degrees.
WALL_CARD_FRICTION = 1.2
#: Heading of the push (and of the wall's normal): toward +y.
WALL_HEADING_RAD = math.pi / 2

INITIAL_CENTER = (0.45, 0.0)
TARGET_CENTER = (0.42, -0.27)


def card(x: float, y: float, yaw: float, *, name: str = "card", friction: float = CARD_FRICTION) -> ObjectSpec:
    """The thin card lying flat at (x, y) with heading ``yaw``."""
    return ObjectSpec(
        name=name,
        shape=Shape.box,
        size=CARD_SIZE,
        mass=CARD_MASS_KG,
        friction=friction,
        color=CARD_COLOR,
        pose=Pose(position=(x, y, CARD_SIZE[2] / 2), orientation=quat_from_yaw(yaw)),
    )


def flat_target(rng: np.random.Generator, center: tuple[float, float], *, on_pad: bool = False) -> TargetSpec:
    """A randomised flat target pose for the card (the paper's +-5 cm, +-30 degrees), on the target pad
    (:func:`~adaptpnp.benchmarks.common.target_pad` centred at ``center``) when ``on_pad``, else on the table."""
    tx, ty, tyaw = jitter(rng, center)
    base = PAD_HEIGHT_M if on_pad else 0.0
    return TargetSpec(
        object="card",
        pose=Pose(position=(tx, ty, base + CARD_SIZE[2] / 2), orientation=quat_from_yaw(tyaw)),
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
    heading: float = 0.0,
) -> FixtureSpec:
    """A thin box rotated about world y whose top face rises toward +x at ``angle`` from ``foot_x``.

    The plate is lowered until its lowest corner is just inside the scene validator's tolerance
    below the table top, so its upper face starts flush with the table (no step for the card to jam on).
    With ``heading`` the whole plate is turned about world z through the origin: ``foot_x`` and ``y`` are
    then coordinates along and across the rising direction (``heading=0``: world x and y).
    """
    length = rise_m / math.sin(angle)
    run = rise_m / math.tan(angle)
    normal = np.array([-math.sin(angle), 0.0, math.cos(angle)])
    mid = np.array([foot_x + run / 2, y, table_top + rise_m / 2]) - normal * thickness / 2
    q = quat_from_euler(0.0, -angle, 0.0)
    corners = box_corners(tuple(mid), q, (length, width_m, thickness))
    mid[2] += table_top - 0.75 * PENETRATION_TOLERANCE_M - float(corners[:, 2].min())
    if heading:
        c, s_ = math.cos(heading), math.sin(heading)
        mid = np.array([c * mid[0] - s_ * mid[1], s_ * mid[0] + c * mid[1], mid[2]])
        q = quat_multiply(quat_from_yaw(heading), q)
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


def wall_fixtures() -> list[FixtureSpec]:
    """The low wall along world x (face toward -y) and the 60-degree plate chamfering its face."""
    wall = FixtureSpec(
        name="wall",
        shape=Shape.box,
        size=(WALL_LENGTH_M, WALL_THICKNESS_M, WALL_HEIGHT_M),
        friction=WALL_FRICTION,
        color=(0.5, 0.5, 0.55, 1.0),
        pose=Pose(position=(WALL_X, WALL_FACE_Y + WALL_THICKNESS_M / 2, WALL_HEIGHT_M / 2)),
    )
    # in the plate's frame (heading +90 degrees) "x" runs along world +y and "y" along world -x
    chamfer = sloped_plate(
        "chamfer",
        foot_x=WALL_FACE_Y - CHAMFER_HEIGHT_M / math.tan(CHAMFER_ANGLE_RAD),
        rise_m=CHAMFER_HEIGHT_M,
        angle=CHAMFER_ANGLE_RAD,
        width_m=WALL_LENGTH_M,
        y=-WALL_X,
        friction=CHAMFER_FRICTION,
        heading=WALL_HEADING_RAD,
    )
    return [wall, chamfer]


def make_scene(seed: int) -> SceneSpec:
    """The Wall scene for a seed."""
    rng = np.random.default_rng([seed, 0x3A11])
    x, y, yaw = jitter(rng, INITIAL_CENTER, WALL_HEADING_RAD)
    return SceneSpec(
        name=scene_name("wall", seed),
        kind="extrinsic_dexterity",
        robot=default_robot(),
        table=default_table(),
        fixtures=[*wall_fixtures(), target_pad(TARGET_CENTER)],
        objects=[card(x, y, yaw, friction=WALL_CARD_FRICTION)],
        **default_cameras(default_table()),
        target=flat_target(rng, TARGET_CENTER, on_pad=True),
    )


def push_subgoal(x: float) -> Pose:
    """The configuration the push aims at: the card lying on the wall's 60-degree face, its low edge at the foot.

    ``x`` is the card's own position along the wall (the wall spans it), so the push goes straight at the wall.
    The pose is the card leaning on the wall's top edge at the chamfer's angle, long axis along +y.
    """
    local = leaning_pose(0.0, WALL_FACE_Y, WALL_HEIGHT_M, 0.0)
    lx, _, lz = local.position
    length, _, thick = CARD_SIZE
    # leaning_pose puts the card's low edge where its length spans the rise; the chamfer fixes the angle instead
    t = CHAMFER_ANGLE_RAD
    foot = WALL_FACE_Y - WALL_HEIGHT_M / math.tan(t)
    cy = foot + (length / 2) * math.cos(t) - (thick / 2) * math.sin(t)
    cz = (length / 2) * math.sin(t) + (thick / 2) * math.cos(t)
    del lx, lz
    q = quat_multiply(quat_from_yaw(WALL_HEADING_RAD), quat_from_euler(0.0, -t, 0.0))
    return Pose(position=(x, cy, cz), orientation=q)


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
        oracle_plan=oracle_plan,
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
    "wall_fixtures",
]
