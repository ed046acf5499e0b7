"""Which face an object rests on and how it leans, from its pose in the world: the push skill's resting geometry.

Kept apart from the push law (:mod:`.push`) that uses it: an object's up axis (:func:`resting_axis`, whatever the
scene calls its axes), its tilt off that face, the direction it leans and its heading about the up axis.
"""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import ObjectSpec, Shape
from adaptpnp.geometry import quat_from_yaw, quat_to_matrix

#: The body axis a scene's object conventionally rests with up (the default of :func:`tilt`).
BODY_Z = np.array([0.0, 0.0, 1.0])


def plan_rise(pose: Pose, length: float, up: np.ndarray = BODY_Z) -> float:
    """How much a push of ``length`` (horizontal, beyond contact) must rise to follow an object up its incline."""
    return length * math.tan(min(tilt(pose, up), math.radians(60.0)))


def resting_axis(spec: ObjectSpec, pose: Pose) -> np.ndarray:
    """The body axis (a unit vector of the body frame) that points up, or down, when the object rests in ``pose``.

    The axis nearest world z, whatever the scene calls it: a box described with its thin axis along body y lying
    on its large face rests with body y up. An object leaning more than 20 degrees (a card on a wall) counts as
    resting on the face it lies on: of the axes within 70 degrees of vertical, the one across its thinnest extent.
    A mesh rests on its hull's stable poses, which need not put any body axis up (a duck on its side leans 15
    degrees off its nearest axis, so it counted as a goal tilted on a fixture and was never turned): its up axis
    is the body direction pointing up in ``pose``, so the pose it starts in lies flat.
    """
    m = quat_to_matrix(pose.orientation)
    if spec.shape is Shape.mesh:
        return np.asarray(m[2, :], dtype=float)  # R^T z: world up in the body frame
    off = [math.acos(min(1.0, abs(float(m[2, i])))) for i in range(3)]
    best = min(range(3), key=lambda i: off[i])
    if off[best] > math.radians(20.0):
        near = [i for i in range(3) if off[i] <= math.radians(70.0)]
        best = min(near, key=lambda i: (spec.size[i], off[i]))
    axis = np.zeros(3)
    axis[best] = 1.0
    return axis


def tilt(pose: Pose, up: np.ndarray = BODY_Z) -> float:
    """How far a pose leans off resting on the face ``up`` (a body axis, :func:`resting_axis`; body z unless
    given) points away from, radians: the angle between that axis and world z, folded so that an object turned
    over (the axis down, as a carry may set a card down) lying flat leans 0, not 180 degrees; a box is the same
    upside down (unfolded, a turned-over card would count as a goal tilted up on a fixture)."""
    world_up = quat_to_matrix(pose.orientation) @ np.asarray(up, dtype=float)
    t = math.acos(float(np.clip(world_up[2], -1.0, 1.0)))
    return min(t, math.pi - t)


def tilt_axis(pose: Pose, up: np.ndarray = BODY_Z) -> np.ndarray:
    """Unit horizontal direction in which a tilted pose leans (its up-facing side's normal, projected): the push axis.

    A card leaning on a wall or lying on a ramp leans along its long axis, a card standing in a slot across its
    width; the push drives the object along this axis, and the fixture sets where across it the object rests.
    """
    world_up = quat_to_matrix(pose.orientation) @ np.asarray(up, dtype=float)
    lean = world_up[:2] * (1.0 if world_up[2] >= 0.0 else -1.0)  # the up-facing side is +up or, turned over, -up
    norm = float(np.linalg.norm(lean))
    if norm < 1e-6:
        yaw = heading_yaw(pose, up)
        return np.array([math.cos(yaw), math.sin(yaw)])
    return lean / norm


def heading_yaw(pose: Pose, up: np.ndarray = BODY_Z) -> float:
    """Heading of the pose (radians): the world yaw of the first body axis across ``up`` (body x when body z or
    body y is up, body y when body x is), projected on the table."""
    i = 1 if abs(float(up[0])) > 0.5 else 0
    axis = quat_to_matrix(pose.orientation)[:, i]
    return math.atan2(float(axis[1]), float(axis[0]))


def heading_pose(pose: Pose, up: np.ndarray = BODY_Z) -> Pose:
    """``pose`` with its orientation replaced by the pure heading (:func:`heading_yaw`): tilt dropped."""
    return Pose(position=pose.position, orientation=quat_from_yaw(heading_yaw(pose, up)))
