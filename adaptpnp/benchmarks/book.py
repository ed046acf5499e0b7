"""Book: retrieve a book standing tightly among its neighbours on a shelf and place it on the table.

Description
    A 0.16 x 0.058 x 0.22 m book (0.6 kg; depth along its x axis, thickness along y, height along z)
    stands upright in a row of books on a low, open-backed shelf that stands on the table: two
    neighbour books on each side (static fixtures as thick and tall, 1.5 cm shallower, 1.5 mm apart)
    and a bookend at each end of the row, on a 4 mm shelf board. The book is 5.8 cm thick, but its
    neighbours are flush with it at the back and the top and only 1.5 cm short of its spine, so no
    finger fits beside it: it cannot be grasped where it stands (across its depth or height it is
    wider than the 8 cm aperture). As in the paper ("the robot
    rotates the blue book to retrieve it from the shelf"), it must first be rotated: the closed
    fingertips poke its back face high, so it tips forward out of the row about its bottom front
    edge and comes to rest on its front (spine) face in front of the shelf, 16 cm tall and 5.8 cm wide.
    There it can be grasped across its thickness and carried to the target pose on the table.

Randomisation (per seed, uniform)
    The whole shelf with the book in its slot: centre (0.56, 0.0) m +- 5 cm in x and y, heading
    +- 10 degrees. Target: the book resting on its spine face at (0.36, 0.33) m +- 5 cm in x and y,
    heading +- 30 degrees about the vertical. The book's body axes are x along its height, y across
    its thickness and z along its depth, so the target (spine down) is a plain heading about z.

Success condition
    Book centre within 3 cm of the target centre and geodesic orientation error under 10 degrees,
    minimised over the book's symmetries.

Oracle plan
    ``rotate(book, place="target")`` (tip it out of the row onto its spine face; the sub-goal's face
    decides the rotation, the support edge nearest the target is the front one), ``grasp(book)``,
    ``moveto(book, place="target")``, ``release()``.

Deviation from the paper
    The paper's shelf and book sizes are not given. The book is thick (5.8 cm, a dictionary): the
    flat face of the closed fingertips is 5.2 cm wide and must push its back without touching the
    neighbours (measured: poking a 3 cm book with one finger's narrow, slanted side wedges under its
    top edge and never tips it; pressing on its top and dragging chattered and slid off). The shelf has
    no back panel: the arm reaches over the row to poke the book's back face. The shelf board is
    rubbery (friction 1.0) so the poked book tips about its front edge instead of sliding; the
    rotation puts it on the table in front of the shelf, where the twin (which samples on the table)
    can rehearse it. The book's heading
    follows its slot, so it varies +- 10 degrees (the shelf's) instead of the paper's +- 30 degrees:
    beyond that the arm cannot reach behind the book with the hand pointing down. The book's
    friction is 1.0 (0.5 against the table), so poked high it tips rather than slides (the
    feasibility study's tip-over design). The target rests on the book's spine face (the face the
    rotation puts down), because the executor's moveto keeps the grasped object's roll and pitch.
    The study's alternative designs (a slide-out with a low-friction shelf; a shelf lip a tilted
    book rests on) were not used.
"""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.benchmarks import BenchmarkTask, register, scene_name
from adaptpnp.benchmarks.common import POSITION_NOISE_M, YAW_NOISE_RAD, default_cameras, default_robot, default_table
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.observation import SceneDescription
from adaptpnp.contracts.plan import PlanSkeleton, PlanStep, Primitive
from adaptpnp.contracts.scene import FixtureSpec, ObjectSpec, SceneSpec, Shape, TargetSpec, Tolerances
from adaptpnp.geometry import quat_from_axis_angle, quat_from_yaw, quat_multiply, rotate

#: Depth (spine to fore-edge), thickness and height of the book, metres.
DEPTH_M, THICKNESS_M, HEIGHT_M = 0.16, 0.058, 0.22
#: The book's body axes: x along its height, y across its thickness, z along its depth (spine to fore-edge),
#: so that lying on its spine after the rotation its z axis points up and its heading is a plain yaw.
BOOK_SIZE = (HEIGHT_M, THICKNESS_M, DEPTH_M)
BOOK_MASS_KG = 0.6
BOOK_FRICTION = 1.0
#: Gap between neighbouring books, metres.
GAP_M = 0.0015
NEIGHBOURS_PER_SIDE = 2
#: The neighbours are this much shallower than the book, flush with it at the back: its spine stands out in front.
SPINE_PROUD_M = 0.015
NEIGHBOUR_SIZE = (HEIGHT_M, THICKNESS_M, DEPTH_M - SPINE_PROUD_M)
BOOKEND_SIZE = (HEIGHT_M, 0.01, DEPTH_M - SPINE_PROUD_M)
SHELF_CENTER = (0.56, 0.0)
#: The shelf board under the row: thickness (metres) and friction (a rubbery liner: books do not slide on it).
BOARD_THICKNESS_M = 0.004
BOARD_FRICTION = 1.0
SHELF_YAW_NOISE_RAD = math.radians(10.0)
TARGET_CENTER = (0.36, 0.33)


def shelved_orientation(yaw: float) -> tuple[float, float, float, float]:
    """Standing in the shelf turned ``yaw``: height (body x) vertical, depth (body z) toward the shelf's back."""
    return quat_multiply(quat_from_yaw(yaw), quat_from_axis_angle((0.0, 1.0, 0.0), math.pi / 2))


def make_scene(seed: int) -> SceneSpec:
    """The Book scene for a seed."""
    rng = np.random.default_rng([seed, 0xB00C])
    cx = SHELF_CENTER[0] + rng.uniform(-POSITION_NOISE_M, POSITION_NOISE_M)
    cy = SHELF_CENTER[1] + rng.uniform(-POSITION_NOISE_M, POSITION_NOISE_M)
    yaw = float(rng.uniform(-SHELF_YAW_NOISE_RAD, SHELF_YAW_NOISE_RAD))
    tx = TARGET_CENTER[0] + rng.uniform(-POSITION_NOISE_M, POSITION_NOISE_M)
    ty = TARGET_CENTER[1] + rng.uniform(-POSITION_NOISE_M, POSITION_NOISE_M)
    tyaw = float(rng.uniform(-YAW_NOISE_RAD, YAW_NOISE_RAD))
    q = quat_from_yaw(yaw)  # the shelf's frame: x from the spines to the back, y along the row
    q_body = shelved_orientation(yaw)
    z = BOARD_THICKNESS_M + HEIGHT_M / 2
    center = np.array([cx, cy, z])

    def along_row(offset: float, back: float = 0.0) -> tuple[float, float, float]:
        p = center + rotate(q, (back, offset, 0.0))
        return (float(p[0]), float(p[1]), float(p[2]))

    fixtures = []
    pitch = THICKNESS_M + GAP_M
    for side, sign in (("left", 1.0), ("right", -1.0)):
        for k in range(1, NEIGHBOURS_PER_SIDE + 1):
            fixtures.append(
                FixtureSpec(
                    name=f"book_{side}{k}",
                    size=NEIGHBOUR_SIZE,
                    pose=Pose(position=along_row(sign * k * pitch, SPINE_PROUD_M / 2), orientation=q_body),
                    friction=0.5,
                    color=(0.35, 0.55, 0.35, 1.0) if k % 2 else (0.75, 0.65, 0.3, 1.0),
                )
            )
        end = NEIGHBOURS_PER_SIDE * pitch + THICKNESS_M / 2 + GAP_M + BOOKEND_SIZE[1] / 2
        fixtures.append(
            FixtureSpec(
                name=f"bookend_{side}",
                size=BOOKEND_SIZE,
                pose=Pose(position=along_row(sign * end, SPINE_PROUD_M / 2), orientation=q_body),
                friction=0.5,
                color=(0.4, 0.3, 0.25, 1.0),
            )
        )
    row = 2 * (NEIGHBOURS_PER_SIDE * pitch + THICKNESS_M / 2 + 2 * GAP_M + BOOKEND_SIZE[1])
    fixtures.append(
        FixtureSpec(
            name="shelf_board",
            size=(DEPTH_M, row, BOARD_THICKNESS_M),
            pose=Pose(position=(cx, cy, BOARD_THICKNESS_M / 2), orientation=q),
            friction=BOARD_FRICTION,
            color=(0.55, 0.4, 0.3, 1.0),
        )
    )
    book = ObjectSpec(
        name="book",
        shape=Shape.box,
        size=BOOK_SIZE,
        mass=BOOK_MASS_KG,
        friction=BOOK_FRICTION,
        color=(0.15, 0.3, 0.85, 1.0),
        pose=Pose(position=(cx, cy, z), orientation=q_body),
    )
    return SceneSpec(
        name=scene_name("book", seed),
        kind="extrinsic_dexterity",
        robot=default_robot(),
        table=default_table(),
        fixtures=fixtures,
        objects=[book],
        **default_cameras(default_table()),
        target=TargetSpec(
            object="book",
            pose=Pose(position=(tx, ty, DEPTH_M / 2), orientation=quat_from_yaw(tyaw)),
            tolerances=Tolerances(position_m=0.03, orientation_deg=10.0),
        ),
    )


def oracle_plan(description: SceneDescription) -> PlanSkeleton:
    """Rotate the book out of the row onto its spine, grasp it across its thickness, carry it, release."""
    book = description.target_object
    return PlanSkeleton(
        steps=[
            PlanStep(primitive=Primitive.rotate, object=book, params={"place": "target"}),
            PlanStep(primitive=Primitive.grasp, object=book),
            PlanStep(primitive=Primitive.moveto, object=book, params={"place": "target"}),
            PlanStep(primitive=Primitive.release),
        ],
        reasoning=(
            f"'{book}' stands between neighbours flush with it on both sides, so no finger fits beside it and it "
            "cannot be grasped where it stands. Tipping it forward about its bottom front edge (the support edge "
            "nearest the target) lays it on its spine in front of the shelf, where it is 3 cm wide and free; then "
            "grasp it, carry it to the target and release it."
        ),
    )


TASK = register(
    BenchmarkTask(
        name="book",
        kind="extrinsic_dexterity",
        description="Tip a book out of a tight row on a shelf, then pick it and place it at a 6D target on the table.",
        instruction="Take the blue book out of the shelf and put it on the translucent target pose.",
        make_scene=make_scene,
        oracle_plan=oracle_plan,
    )
)
