"""Box: bring a box that is too wide for the gripper in every resting state into alignment with a 6D target.

Description
    A 0.18 x 0.12 x 0.09 m box (0.6 kg) rests on the table, either lying (on its 0.18 x 0.12 face,
    9 cm tall) or standing on end (on its 0.12 x 0.09 face, 18 cm tall). Every horizontal extent in
    both states (18, 12 / 12, 9 cm) exceeds the Panda gripper's 8 cm aperture, so it cannot be
    grasped from above; it must be manipulated non-prehensilely onto its translucent target pose,
    which always lies on the 0.18 x 0.12 face. Lying: push it (translate and turn in SE(2)).
    Standing: rotate it about a support edge onto the lying face (poke high on its side), then push.

Initial state by seed
    ``seed % 10 < 5``: lying; ``seed % 10 >= 5``: standing. A run of ten consecutive seeds starting at a
    multiple of ten has five of each, as in the paper. Seeds 0-4 are lying on purpose: the walking
    skeleton's demo (``adaptpnp demo --task box --seed 0..4``) and its tests use them with the
    offline planner.

Randomisation (per seed, uniform)
    Initial centre (0.45, -0.10) m +- 5 cm in x and y, heading +- 30 degrees; target centre
    (0.52, 0.10) m +- 5 cm in x and y, heading +- 30 degrees, lying. Standing, the box's 9 cm axis
    (the one that points up when lying) lies along world y before the heading noise, so it tips
    toward the target's side.

Success condition
    Object centre within 3 cm of the target centre and geodesic orientation error under
    10 degrees, minimised over the box's symmetries (a box turned 180 degrees is aligned).

Deviation from the paper
    The paper does not give the box's size or mass; 0.18 x 0.12 x 0.09 m was chosen so that no
    resting state is graspable (the smallest horizontal extent, 9 cm, exceeds the 8 cm aperture)
    while standing on end is still stable (its 9 cm x 12 cm base under an 18 cm height). The box's
    friction is 1.0 (0.5 against the 0.5 table: pybullet multiplies them), the tip-over design the
    feasibility study measured (10/10 with table x object friction near 0.5): with 0.25 a box poked
    high on its side slides instead of tipping. The target is always lying.
"""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.benchmarks import BenchmarkTask, register, scene_name
from adaptpnp.benchmarks.common import default_cameras, default_robot, default_table, jitter
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.observation import SceneDescription
from adaptpnp.contracts.plan import PlanSkeleton, PlanStep, Primitive
from adaptpnp.contracts.scene import ObjectSpec, SceneSpec, Shape, TargetSpec, Tolerances
from adaptpnp.geometry import quat_from_axis_angle, quat_from_yaw, quat_multiply, quat_to_matrix

BOX_SIZE = (0.18, 0.12, 0.09)
BOX_MASS_KG = 0.6
BOX_FRICTION = 1.0
INITIAL_CENTER = (0.45, -0.10)
TARGET_CENTER = (0.52, 0.10)


def is_standing(seed: int) -> bool:
    """Whether the box starts standing on end for a seed (``seed % 10 >= 5``)."""
    return seed % 10 >= 5


def standing_orientation(yaw: float) -> tuple[float, float, float, float]:
    """Standing on end (body x up), the body z axis along world -y turned by ``yaw`` about world z."""
    up = quat_from_axis_angle((0.0, 1.0, 0.0), -math.pi / 2)  # body x -> world +z, body z -> world -x
    return quat_multiply(quat_from_yaw(yaw + math.pi / 2), up)


def make_scene(seed: int) -> SceneSpec:
    """The Box scene for a seed (lying for ``seed % 10 < 5``, standing otherwise)."""
    rng = np.random.default_rng([seed, 0xB0C5])
    x, y, yaw = jitter(rng, INITIAL_CENTER)
    tx, ty, tyaw = jitter(rng, TARGET_CENTER)
    lying_z = BOX_SIZE[2] / 2
    if is_standing(seed):
        pose = Pose(position=(x, y, BOX_SIZE[0] / 2), orientation=standing_orientation(yaw))
    else:
        pose = Pose(position=(x, y, lying_z), orientation=quat_from_yaw(yaw))
    box = ObjectSpec(
        name="box",
        shape=Shape.box,
        size=BOX_SIZE,
        mass=BOX_MASS_KG,
        friction=BOX_FRICTION,
        color=(0.85, 0.35, 0.2, 1.0),
        pose=pose,
    )
    return SceneSpec(
        name=scene_name("box", seed),
        kind="alignment",
        robot=default_robot(),
        table=default_table(),
        objects=[box],
        **default_cameras(default_table()),
        target=TargetSpec(
            object="box",
            pose=Pose(position=(tx, ty, lying_z), orientation=quat_from_yaw(tyaw)),
            tolerances=Tolerances(position_m=0.03, orientation_deg=10.0),
        ),
    )


def oracle_plan(description: SceneDescription) -> PlanSkeleton:
    """The known-correct plan from the scene description: rotate first when the box rests on another face."""
    box = next(b for b in description.bodies if b.name == description.target_object)
    target_up = True
    if description.target_pose is not None:
        target_up = bool(quat_to_matrix(description.target_pose.orientation)[2, 2] > math.cos(math.radians(10)))
    standing = box.upright != target_up
    steps = [PlanStep(primitive=Primitive.push, object=box.name, params={"place": "target"})]
    reasoning = "The box is wider than the gripper in every resting state, so it is pushed to the target"
    if standing:
        steps.insert(0, PlanStep(primitive=Primitive.rotate, object=box.name, params={"place": "target"}))
        reasoning += "; it rests on another face than the target's, so it is first tipped over about a support edge"
    return PlanSkeleton(steps=steps, reasoning=reasoning + ".")


TASK = register(
    BenchmarkTask(
        name="box",
        kind="alignment",
        description="Bring a box too wide for the gripper (lying or standing) into alignment with a 6D target pose.",
        instruction="Move the box to the translucent target pose.",
        make_scene=make_scene,
        oracle_plan=oracle_plan,
    )
)
