"""Box: push a box that is too wide for the gripper into alignment with a 6D target pose.

Description
    A 0.16 x 0.12 x 0.06 m box (0.5 kg) lies on the table. Both horizontal extents exceed the
    Panda gripper's 8 cm aperture, so it cannot be grasped from above; it must be pushed
    (translated and turned in SE(2)) onto its translucent target pose.

Randomisation (per seed, uniform)
    Initial centre (0.45, -0.10) m +- 5 cm in x and y, heading +- 30 degrees; target centre
    (0.52, 0.10) m +- 5 cm in x and y, heading +- 30 degrees.

Success condition
    Object centre within 3 cm of the target centre and geodesic orientation error under
    10 degrees, minimised over the box's symmetries (a box turned 180 degrees is aligned).

Deviation from the paper
    Issue 3 adds the standing initial state (five standing, five lying in a run of ten); this
    version has the lying state only.
"""

from __future__ import annotations

import numpy as np

from adaptpnp.benchmarks import BenchmarkTask, register
from adaptpnp.benchmarks.common import default_camera, default_robot, default_table, jitter
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import ObjectSpec, SceneSpec, Shape, TargetSpec, Tolerances
from adaptpnp.geometry import quat_from_yaw

BOX_SIZE = (0.16, 0.12, 0.06)
INITIAL_CENTER = (0.45, -0.10)
TARGET_CENTER = (0.52, 0.10)


def make_scene(seed: int) -> SceneSpec:
    """The Box scene for a seed."""
    rng = np.random.default_rng([seed, 0xB0C5])
    x, y, yaw = jitter(rng, INITIAL_CENTER)
    tx, ty, tyaw = jitter(rng, TARGET_CENTER)
    z = BOX_SIZE[2] / 2
    box = ObjectSpec(
        name="box",
        shape=Shape.box,
        size=BOX_SIZE,
        mass=0.5,
        friction=0.5,
        color=(0.85, 0.35, 0.2, 1.0),
        pose=Pose(position=(x, y, z), orientation=quat_from_yaw(yaw)),
    )
    return SceneSpec(
        name=f"box-{seed}",
        kind="alignment",
        robot=default_robot(),
        table=default_table(),
        objects=[box],
        camera=default_camera(),
        target=TargetSpec(
            object="box",
            pose=Pose(position=(tx, ty, z), orientation=quat_from_yaw(tyaw)),
            tolerances=Tolerances(position_m=0.03, orientation_deg=10.0),
        ),
    )


TASK = register(
    BenchmarkTask(
        name="box",
        kind="alignment",
        description="Push a box too wide for the gripper into alignment with a 6D target pose.",
        instruction="Move the box to the translucent target pose.",
        make_scene=make_scene,
    )
)
