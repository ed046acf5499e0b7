"""The Franka Panda's gripper geometry, its kinematics and the motion error, shared by the executor (which drives
the arm) and the twin (which holds no arm in its physics world, and checks with :class:`PandaKinematics` whether
the arm could take a candidate's approach, contact or grasp pose).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pybullet as p
import pybullet_data

from adaptpnp.contracts.common import ErrorCode
from adaptpnp.geometry import quat_angle, quat_conjugate, quat_from_euler, quat_multiply, rotate

#: Widest total opening of the gripper, metres (each finger travels 4 cm).
MAX_APERTURE_M = 0.08
#: Half extents of one finger as a box in the tool-centre-point frame (x across, y along closing, z along
#: the approach), and the z of its centre: the pads run from 4.3 cm behind the TCP to the tips 1.15 cm ahead.
FINGER_HALF_EXTENTS_M = (0.011, 0.009, 0.02725)
FINGER_CENTER_Z_M = -0.01575
#: Fingertip bottoms lie this far below the tool centre point (the grasp target frame), metres: the finger box
#: model's, 3.25 mm deeper than the real fingertips (a margin every height planned from it keeps).
FINGERTIP_BELOW_TCP_M = 0.0115
#: Where contact with the fingertips really begins below the tool centre point, metres: the finger collision
#: mesh's lowest point (7.25 mm below the TCP) plus pybullet's 1 mm contact margin, measured as the closest
#: distance from the fingers of a hand pointing down to the table (tests/executor/test_push_thin.py). A push
#: that must reach low (a 5 mm card) aims with this; commanded with the box model's depth, fingertips "3.5 mm"
#: above the table were 6.75 mm above it and passed over the card.
FINGERTIP_CONTACT_BELOW_TCP_M = 0.00825

PANDA_URDF = "franka_panda/panda.urdf"
ARM_JOINT_NAMES = tuple(f"panda_joint{i}" for i in range(1, 8))
TCP_LINK_NAME = "panda_grasptarget"
#: A comfortable configuration with the hand pointing down over the workspace (IK rest pose).
READY_JOINTS = (0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785)
#: Height of the shoulder (joint 2) above the base, and the farthest a hand position may lie from it.
SHOULDER_HEIGHT_M = 0.333
MAX_REACH_M = 0.94
#: IK tolerances of a solution checked by forward kinematics.
IK_TOL_M = 0.002
IK_TOL_RAD = math.radians(2.0)


class MotionError(Exception):
    """A motion could not be planned or executed; carries a closed-set code and a human message."""

    def __init__(self, code: ErrorCode, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


def top_down_orientation(yaw: float) -> tuple[float, float, float, float]:
    """Hand pointing straight down, rotated ``yaw`` about world z; the fingers close along (sin yaw, -cos yaw)."""
    return quat_from_euler(math.pi, 0.0, yaw)


def load_panda(client: int, base_pos: Sequence[float], base_orn: Sequence[float]) -> int:
    """The Panda URDF (pybullet_data's ``franka_panda/panda.urdf``) as a fixed-base body in ``client``."""
    return p.loadURDF(
        f"{pybullet_data.getDataPath()}/{PANDA_URDF}",
        basePosition=base_pos,
        baseOrientation=base_orn,
        useFixedBase=True,
        flags=p.URDF_USE_INERTIA_FROM_FILE,
        physicsClientId=client,
    )


class PandaKinematics:
    """A kinematic copy of the Panda in a private pybullet DIRECT client: IK and FK, never any physics.

    The executor's :class:`services.executor.arm.Arm` solves on one beside its physics world; the twin keeps one
    per process (:mod:`services.twin.reach`). ``calculateInverseKinematics`` honours joint limits only with the
    null-space arguments, and then stops a few millimetres short, so :meth:`solve` runs null-space solves (inside
    the limits, pulled towards :meth:`canonical_joints`) followed by plain refinements and checks every answer by
    forward kinematics: position within ``tol_m``, orientation within ``tol_rad``, every joint within its limits.
    """

    def __init__(self, base_position: Sequence[float], base_orientation: Sequence[float]) -> None:
        self.base_position = np.asarray(base_position, dtype=float)
        self.base_orientation = tuple(float(v) for v in base_orientation)
        self.client = p.connect(p.DIRECT)
        self.body = load_panda(self.client, base_position, base_orientation)
        n = p.getNumJoints(self.body, physicsClientId=self.client)
        info = [p.getJointInfo(self.body, j, physicsClientId=self.client) for j in range(n)]
        names = {i[1].decode(): j for j, i in enumerate(info)}
        links = {i[12].decode(): j for j, i in enumerate(info)}
        self.arm_joints = [names[name] for name in ARM_JOINT_NAMES]
        self.tcp_link = links[TCP_LINK_NAME]
        self.lower = np.array([info[j][8] for j in self.arm_joints])
        self.upper = np.array([info[j][9] for j in self.arm_joints])
        self._null_lower = [*self.lower, 0.0, 0.0]
        self._null_upper = [*self.upper, 0.04, 0.04]
        self._null_range = [u - lo for u, lo in zip(self._null_upper, self._null_lower, strict=True)]

    def close(self) -> None:
        """Disconnect the private client."""
        if self.client >= 0:
            try:
                p.disconnect(physicsClientId=self.client)
            finally:
                self.client = -1

    def set(self, q: Sequence[float]) -> None:
        """Set the copy's arm joints."""
        for j, v in zip(self.arm_joints, q, strict=True):
            p.resetJointState(self.body, j, float(v), physicsClientId=self.client)

    def fk(self, q: Sequence[float]) -> tuple[np.ndarray, tuple[float, float, float, float]]:
        """Tool centre point pose for joint angles ``q``."""
        self.set(q)
        ls = p.getLinkState(self.body, self.tcp_link, computeForwardKinematics=True, physicsClientId=self.client)
        return np.asarray(ls[4], dtype=float), tuple(ls[5])  # type: ignore[return-value]

    def ik_once(
        self, pos: Sequence[float], orn: Sequence[float], *, null_space: bool, rest: Sequence[float]
    ) -> np.ndarray:
        """One ``calculateInverseKinematics`` from the copy's current joints (with the null space: inside the limits,
        pulled towards ``rest``)."""
        kwargs = {}
        if null_space:
            kwargs = {
                "lowerLimits": self._null_lower,
                "upperLimits": self._null_upper,
                "jointRanges": self._null_range,
                "restPoses": [*rest, 0.02, 0.02],
            }
        sol = p.calculateInverseKinematics(
            self.body,
            self.tcp_link,
            list(pos),
            list(orn),
            maxNumIterations=200,
            residualThreshold=1e-7,
            physicsClientId=self.client,
            **kwargs,
        )
        return np.asarray(sol[: len(self.arm_joints)], dtype=float)

    def check(self, q: np.ndarray, pos: Sequence[float], orn: Sequence[float]) -> tuple[float, float, bool]:
        """Forward check of ``q``: position error (m), orientation error (rad), whether every joint is in its limits."""
        fpos, forn = self.fk(q)
        within = bool(np.all(q >= self.lower - 1e-4) and np.all(q <= self.upper + 1e-4))
        return float(np.linalg.norm(fpos - np.asarray(pos))), quat_angle(forn, orn), within

    def shoulder_distance(self, pos: Sequence[float]) -> float:
        """Distance of a hand position from the shoulder (beyond :data:`MAX_REACH_M` nothing reaches it)."""
        shoulder = self.base_position + np.array([0.0, 0.0, SHOULDER_HEIGHT_M])
        return float(np.linalg.norm(np.asarray(pos, dtype=float) - shoulder))

    def canonical_joints(self, pos: Sequence[float], orn: Sequence[float]) -> np.ndarray:
        """The ready pose turned towards ``pos``, with the wrist angle matching the hand's heading in ``orn``."""
        inv_base = quat_conjugate(self.base_orientation)
        rel = rotate(inv_base, np.asarray(pos, dtype=float) - self.base_position)
        q = np.asarray(READY_JOINTS, dtype=float).copy()
        q[0] = float(np.clip(math.atan2(rel[1], rel[0]), self.lower[0], self.upper[0]))
        hand = rotate(quat_multiply(inv_base, orn), (1.0, 0.0, 0.0))
        yaw = math.atan2(hand[1], hand[0])
        q7 = (READY_JOINTS[6] + q[0] - yaw + math.pi) % (2 * math.pi) - math.pi
        q[6] = float(np.clip(q7, self.lower[6], self.upper[6]))
        return q

    def solve(
        self,
        pos: Sequence[float],
        orn: Sequence[float],
        seeds: Sequence[np.ndarray],
        *,
        tol_m: float = IK_TOL_M,
        tol_rad: float = IK_TOL_RAD,
    ) -> tuple[np.ndarray | None, tuple[float, float]]:
        """Joint angles within the limits putting the tool centre point at ``(pos, orn)``, tried from each seed in
        turn (two null-space solves towards :meth:`canonical_joints`, three plain refinements, a forward check);
        ``(None, best (m, rad) residual within the limits)`` when no seed gets within tolerance."""
        rest = self.canonical_joints(pos, orn)
        best = (math.inf, math.inf)
        for seed in seeds:
            self.set(seed)
            q = seed
            for _ in range(2):
                q = self.ik_once(pos, orn, null_space=True, rest=rest)
                self.set(q)
            for _ in range(3):
                q = self.ik_once(pos, orn, null_space=False, rest=rest)
                self.set(q)
            err, aerr, within = self.check(q, pos, orn)
            if within and err < tol_m and aerr < tol_rad:
                return q, (err, aerr)
            if within:
                best = min(best, (err, aerr))
        return None, best

    def refine(
        self,
        pos: Sequence[float],
        orn: Sequence[float],
        q_seed: Sequence[float],
        *,
        tol_m: float = IK_TOL_M,
        tol_rad: float = IK_TOL_RAD,
    ) -> np.ndarray | None:
        """A nearby solution from ``q_seed`` (for consecutive waypoints); None if not within tolerance or more than
        0.5 rad from the seed in some joint."""
        self.set(q_seed)
        q = self.ik_once(pos, orn, null_space=True, rest=self.canonical_joints(pos, orn))
        self.set(q)
        for _ in range(2):
            q = self.ik_once(pos, orn, null_space=False, rest=q_seed)
            self.set(q)
        err, aerr, within = self.check(q, pos, orn)
        if within and err < tol_m and aerr < tol_rad and float(np.max(np.abs(q - np.asarray(q_seed)))) < 0.5:
            return q
        return None


__all__ = [
    "FINGERTIP_BELOW_TCP_M",
    "FINGERTIP_CONTACT_BELOW_TCP_M",
    "FINGER_CENTER_Z_M",
    "FINGER_HALF_EXTENTS_M",
    "MAX_APERTURE_M",
    "MAX_REACH_M",
    "READY_JOINTS",
    "MotionError",
    "PandaKinematics",
    "load_panda",
    "top_down_orientation",
]
