"""IK reachability of sub-goal candidates: would the arm's kinematics take the hand where the skill needs it?

The twin's physics world holds no arm. Reachability is checked on a kinematics-only Panda
(:class:`adaptpnp.panda.PandaKinematics`: the executor's URDF and IK, in a separate pybullet DIRECT client that
never steps), one per process and robot base pose (:func:`kinematics`). For each candidate the hand poses the
step's skill needs (:func:`hand_poses`), each with the alternative hand headings that do the same job:

``push``
    The pre-contact pose behind the object at its current pose along the push (``candidate - current``, planar;
    the radial direction from the base when the candidate barely moves), :data:`PUSH_GAP_M` outside its
    rearmost extent, fingertips at half its height; and the contact pose behind the candidate (the end of the
    push). Hand pointing down, closing axis across the push, either way round.
``push`` with a tool
    The hand holding the tool at the candidate's tool pose (:mod:`services.twin.tools`): the grasp point on the
    handle, top-down, as the tool skill takes it.
``rotate``
    The pusher contact: the closed fingertips on the current pose's face opposite the tipping direction
    (``candidate - current``), :data:`ROTATE_BELOW_TOP_M` below the object's top (never below its mid-height).
``moveto``
    The hand holding the object at the candidate, and the pre-place pose :data:`PREPLACE_M` above it. With the
    grasp transform (``SampleRequest.held_in_hand``, which the gateway copies from the executor's observation) it is
    the hand pose the moveto skill computes, any symmetric equivalent of the placement (:func:`held_poses`);
    without, an estimate: top-down over the centre, :data:`HOLD_DEPTH_M` below its top, closing across its narrower
    horizontal extent.
``grasp`` next
    The grasp check's collision-free grasps are IK-checked best first (:func:`grasp_ik`).

A pose counts as reachable when some seed (the canonical configuration turned towards it, the ready pose, then
:data:`RANDOM_SEEDS` seeded random ones) gives joints within the limits whose forward kinematics is within
:data:`TOL_M` and :data:`TOL_RAD` of it; beyond :data:`adaptpnp.panda.MAX_REACH_M` from the shoulder it is not
tried. Everything is seeded by ``(request seed, sample id)``, so the verdict is the same in every process.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.plan import Primitive
from adaptpnp.contracts.scene import ObjectSpec, SceneSpec
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import box_corners, pose_invert, pose_multiply, quat_multiply, quat_to_matrix
from adaptpnp.panda import (
    FINGERTIP_BELOW_TCP_M,
    MAX_REACH_M,
    READY_JOINTS,
    MotionError,
    PandaKinematics,
    top_down_orientation,
)

#: Position and orientation tolerance of a reachable pose (forward kinematics of the solution against the target).
TOL_M = 0.01
TOL_RAD = math.radians(5.0)
#: Seeded random configurations tried after the canonical and the ready ones.
RANDOM_SEEDS = 2
#: Gap between the fingertips and the object's face at the push's pre-contact pose (the push skill's approach).
PUSH_GAP_M = 0.04
#: Half the closed fingertips' thickness along the push (they touch the face with this far to their centre).
FINGERTIP_HALF_THICKNESS_M = 0.011
#: Fingertips kept this far above the table top at a contact.
TABLE_CLEARANCE_M = 0.006
#: The rotate skill's fingertips touch this far below the object's top (never below its mid-height).
ROTATE_BELOW_TOP_M = 0.02
#: The held object's top lies this far above the tool centre point in the estimated top-down hold.
HOLD_DEPTH_M = 0.015
#: The pre-place pose lies this far above the place pose.
PREPLACE_M = 0.08
#: A held object is placed with its lowest point this far above the table (the moveto skill's clearance).
PLACE_CLEARANCE_M = 0.005
#: A candidate closer than this to the current pose (planar) pushes along the radial direction from the base.
MIN_PUSH_M = 0.005


@dataclass(frozen=True)
class HandPose:
    """A hand pose a skill needs: a tool-centre-point position and the orientations that do the same job, plus
    ``alternatives``, other (position, orientation) pairs that do it too (one per symmetric equivalent of a held
    object's placement)."""

    label: str
    position: tuple[float, float, float]
    orientations: tuple[tuple[float, float, float, float], ...]
    alternatives: tuple[tuple[tuple[float, float, float], tuple[float, float, float, float]], ...] = ()

    def options(self) -> list[tuple[tuple[float, float, float], tuple[float, float, float, float]]]:
        """Every (position, orientation) that does the job, the main position's first."""
        return [(self.position, orn) for orn in self.orientations] + list(self.alternatives)


_LOCK = threading.Lock()
_KINEMATICS: dict[tuple[float, ...], PandaKinematics] = {}
_PID = [os.getpid()]


def kinematics(spec: SceneSpec) -> PandaKinematics:
    """This process's kinematics-only Panda at the scene's robot base pose (built on first use, never stepped)."""
    base = spec.robot.base_pose
    key = (*base.position, *base.orientation)
    with _LOCK:
        if _PID[0] != os.getpid():  # inherited through fork: pybullet clients do not survive it
            _KINEMATICS.clear()
            _PID[0] = os.getpid()
        kin = _KINEMATICS.get(key)
        if kin is None:
            kin = _KINEMATICS[key] = PandaKinematics(base.position, base.orientation)
        return kin


def reach_rng(seed: int, sample_id: int, salt: int = 0) -> np.random.Generator:
    """The generator of a candidate's random IK seeds (``salt`` tells apart the checks of one candidate)."""
    return np.random.default_rng(np.random.SeedSequence([seed % 2**64, sample_id, 0x1C, salt]))


def solve(
    kin: PandaKinematics, position: Sequence[float], orientation: Sequence[float], rng: np.random.Generator
) -> np.ndarray | None:
    """Joints putting the hand at the pose within :data:`TOL_M` / :data:`TOL_RAD`, or None."""
    if kin.shoulder_distance(position) > MAX_REACH_M:
        return None
    seeds = [kin.canonical_joints(position, orientation), np.asarray(READY_JOINTS, dtype=float)]
    seeds += [rng.uniform(kin.lower, kin.upper) for _ in range(RANDOM_SEEDS)]
    q, _ = kin.solve(position, orientation, seeds, tol_m=TOL_M, tol_rad=TOL_RAD)
    return q


def reachable(kin: PandaKinematics, poses: Sequence[HandPose], rng: np.random.Generator) -> str | None:
    """None when every pose has a joint solution in one of its orientations; else the label of the first without."""
    for hp in poses:
        if not any(solve(kin, pos, orn, rng) is not None for pos, orn in hp.options()):
            return hp.label
    return None


def _unit(v: np.ndarray) -> np.ndarray | None:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-9 else None


def push_direction(spec: SceneSpec, current: Pose, pose: Pose) -> np.ndarray:
    """Planar unit direction of the push from ``current`` to ``pose`` (radial from the base when it barely moves)."""
    d = np.asarray(pose.position[:2], dtype=float) - np.asarray(current.position[:2], dtype=float)
    if float(np.linalg.norm(d)) >= MIN_PUSH_M:
        u = _unit(d)
    else:
        u = _unit(np.asarray(current.position[:2], dtype=float) - np.asarray(spec.robot.base_pose.position[:2]))
    return u if u is not None else np.array([1.0, 0.0])


def _across(u: np.ndarray) -> tuple[tuple[float, float, float, float], ...]:
    """Top-down hand orientations whose closing axis lies across the planar direction ``u`` (both ways round)."""
    yaw = math.atan2(float(u[1]), float(u[0]))
    return (top_down_orientation(yaw), top_down_orientation(yaw + math.pi))


def behind(
    obj: ObjectSpec, pose: Pose, u: np.ndarray, gap: float, fingertip_z: float, label: str, table_top: float
) -> HandPose:
    """The closed fingertips ``gap`` behind the object's rearmost extent along ``u``, at ``fingertip_z``."""
    corners = box_corners(pose.position, pose.orientation, obj.size)
    c = np.asarray(pose.position[:2], dtype=float)
    back = float(np.min((corners[:, :2] - c) @ u))
    xy = c + u * (back - gap - FINGERTIP_HALF_THICKNESS_M)
    z = max(fingertip_z, table_top + TABLE_CLEARANCE_M) + FINGERTIP_BELOW_TCP_M
    return HandPose(label, (float(xy[0]), float(xy[1]), float(z)), _across(u))


def _mid_height(obj: ObjectSpec, pose: Pose) -> float:
    z = box_corners(pose.position, pose.orientation, obj.size)[:, 2]
    return float((z.min() + z.max()) / 2)


def hold_pose(obj: ObjectSpec, pose: Pose, label: str, lift: float = 0.0) -> HandPose:
    """Top-down hand over the object's centre, :data:`HOLD_DEPTH_M` below its top, closing across its narrower
    horizontal extent (raised by ``lift``)."""
    corners = box_corners(pose.position, pose.orientation, obj.size)
    top = float(corners[:, 2].max())
    depth = min(HOLD_DEPTH_M, (top - float(corners[:, 2].min())) / 2)
    m = quat_to_matrix(pose.orientation)
    horizontal = [(obj.size[i], m[:2, i]) for i in range(3) if abs(m[2, i]) < 0.7]
    if horizontal:
        _, axis = min(horizontal, key=lambda row: row[0])  # the fingers close along the narrower extent
        closing = _unit(np.asarray(axis, dtype=float))
    else:
        closing = None
    closing = closing if closing is not None else np.array([0.0, -1.0])
    u = np.array([-closing[1], closing[0]])  # closing = (sin yaw, -cos yaw): u = (cos yaw, sin yaw)
    pos = (float(pose.position[0]), float(pose.position[1]), top - depth + lift)
    return HandPose(label, pos, _across(u))


def held_poses(obj: ObjectSpec, pose: Pose, in_hand: Pose, table_top: float) -> list[HandPose]:
    """The place and pre-place hand poses that put a held object (grasp transform ``in_hand``) at ``pose``, one
    option per symmetric equivalent of the placement, as the moveto skill computes them: the object raised so its
    lowest point clears the table by :data:`PLACE_CLEARANCE_M`, the hand at ``object x in_hand^-1``. (The skill's
    further adjustments for a hand hanging below the object, set down tilted, are not modelled.)"""
    inv = pose_invert(in_hand.as_tuple())
    place: list[tuple[tuple[float, float, float], tuple[float, float, float, float]]] = []
    for g in obj.symmetries():
        orn = quat_multiply(pose.orientation, g)
        lowest = float(box_corners(pose.position, orn, obj.size)[:, 2].min())
        lift = max(0.0, table_top - lowest) + PLACE_CLEARANCE_M
        obj_pos = (pose.position[0], pose.position[1], pose.position[2] + lift)
        hp, ho = pose_multiply((obj_pos, orn), inv)
        place.append(((float(hp[0]), float(hp[1]), float(hp[2])), tuple(float(c) for c in ho)))  # type: ignore[misc]
    pre = [((p[0], p[1], p[2] + PREPLACE_M), o) for p, o in place]
    return [
        HandPose("place (held)", place[0][0], (place[0][1],), tuple(place[1:])),
        HandPose("pre-place (held)", pre[0][0], (pre[0][1],), tuple(pre[1:])),
    ]


def hand_poses(request: SampleRequest, obj: ObjectSpec, current: Pose, pose: Pose) -> list[HandPose]:
    """The hand poses the step's skill needs for a candidate at ``pose`` (see the module docstring); empty for a
    primitive with none here."""
    spec = request.scene
    top = spec.table.height
    primitive = request.step.primitive
    if primitive is Primitive.push and request.step.params.get("tool"):
        return []  # the hand holds the tool, not the object: see services.twin.tools
    if primitive is Primitive.push:
        u = push_direction(spec, current, pose)
        return [
            behind(obj, current, u, PUSH_GAP_M, _mid_height(obj, current), "push pre-contact", top),
            behind(obj, pose, u, 0.0, _mid_height(obj, pose), "push contact at the sub-goal", top),
        ]
    if primitive is Primitive.rotate:
        u = push_direction(spec, current, pose)
        z = box_corners(current.position, current.orientation, obj.size)[:, 2]
        tip = max(float(z.max()) - ROTATE_BELOW_TOP_M, float(z.min() + z.max()) / 2)
        return [behind(obj, current, u, 0.0, tip, "rotate pusher contact", top)]
    if primitive is Primitive.moveto:
        if request.held_in_hand is not None:
            return held_poses(obj, pose, request.held_in_hand, top)
        return [hold_pose(obj, pose, "place"), hold_pose(obj, pose, "pre-place", PREPLACE_M)]
    return []


def grasp_ik(
    kin: PandaKinematics, rng: np.random.Generator
) -> Callable[[Sequence[float], Sequence[float]], np.ndarray]:
    """The ``ik`` callable of :func:`adaptpnp.grasping.plan_grasps` on the twin's kinematics (raises
    :class:`MotionError` ``out_of_reach`` / ``ik_failure`` like the executor's)."""

    def ik(position: Sequence[float], orientation: Sequence[float]) -> np.ndarray:
        if kin.shoulder_distance(position) > MAX_REACH_M:
            raise MotionError(ErrorCode.out_of_reach, "beyond the arm's reach from the shoulder")
        q = solve(kin, position, orientation, rng)
        if q is None:
            raise MotionError(ErrorCode.ik_failure, "no joint solution within the limits")
        return q

    return ik


__all__ = [
    "HandPose",
    "grasp_ik",
    "hand_poses",
    "held_poses",
    "hold_pose",
    "kinematics",
    "reach_rng",
    "reachable",
    "solve",
]
