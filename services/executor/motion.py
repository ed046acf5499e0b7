"""Collision-free joint-space motion planning for the Panda with OMPL's RRT-Connect.

A :class:`MotionPlanner` holds a private pybullet client (a :class:`SceneCollider`) with static copies
of the table, the fixtures and the objects not in the hand, a kinematic copy of the Panda and, when
the hand holds an object, a copy of that object attached to the tool centre point by the grasp
transform. A joint configuration is valid when it is inside the joint limits and neither the arm
nor the held object comes closer than a margin to anything in the scene (the arm's base links may
rest on the table; the fingers may touch the held object).

:meth:`MotionPlanner.plan` first tries the straight joint-space segment; when that collides it runs
OMPL's RRT-Connect (``ompl`` 2.x, nanobind bindings) within a time budget, shortcuts the path and
checks every segment densely again. It raises :class:`MotionError` ``collision`` with the colliding
bodies when the start or goal is in collision or no path was found in time.

OMPL draws from one process-wide random generator, seeded once (the first planner's ``seed``);
planning is reproducible per process, not per call.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import pybullet as p
import pybullet_data

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.scene import SceneSpec
from adaptpnp.geometry import pose_multiply
from services.executor.arm import PANDA_URDF, Arm, MotionError
from services.executor.grasping import SceneCollider

#: Joint-space resolution at which motions are checked for collisions, radians.
RESOLUTION_RAD = 0.015
#: Arm links allowed to touch the table (the base and the first links stand on or beside it).
BASE_LINKS = (-1, 0, 1)

_SEEDED = False


def _seed_ompl(seed: int) -> None:
    global _SEEDED
    if _SEEDED:
        return
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_ERROR)
    ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)
    _SEEDED = True


class MotionPlanner:
    """Validity checking and RRT-Connect planning for one arm in one scene snapshot."""

    def __init__(
        self,
        arm: Arm,
        spec: SceneSpec,
        poses: dict[str, Pose],
        *,
        held: str | None = None,
        held_in_hand: tuple[Sequence[float], Sequence[float]] | None = None,
        margin_m: float = 0.01,
        held_margin_m: float = 0.005,
    ) -> None:
        self.arm = arm
        self.margin = margin_m
        self.held_margin = held_margin_m
        self.collider = SceneCollider(spec, poses, exclude=[held] if held else [])
        cid = self.collider.client
        base = spec.robot.base_pose
        self.robot = p.loadURDF(
            f"{pybullet_data.getDataPath()}/{PANDA_URDF}",
            basePosition=base.position,
            baseOrientation=base.orientation,
            useFixedBase=True,
            physicsClientId=cid,
        )
        aperture = arm.aperture()
        for j in arm.finger_joints:
            p.resetJointState(self.robot, j, aperture / 2, physicsClientId=cid)
        self.held_body: int | None = None
        self.held_in_hand = held_in_hand
        if held is not None and held_in_hand is not None:
            body = spec.object(held)
            self.held_body = self.collider._shape(body, poses.get(held, body.pose))
        self.checks = 0

    def close(self) -> None:
        """Disconnect the planning client."""
        self.collider.close()

    # -- validity -----------------------------------------------------------------------------

    def _set(self, q: Sequence[float]) -> None:
        cid = self.collider.client
        for j, v in zip(self.arm.arm_joints, q, strict=True):
            p.resetJointState(self.robot, j, float(v), physicsClientId=cid)
        if self.held_body is not None and self.held_in_hand is not None:
            ls = p.getLinkState(self.robot, self.arm.tcp_link, computeForwardKinematics=True, physicsClientId=cid)
            pos, orn = pose_multiply((ls[4], ls[5]), self.held_in_hand)
            p.resetBasePositionAndOrientation(self.held_body, pos, orn, physicsClientId=cid)

    def collisions(self, q: Sequence[float]) -> list[str]:
        """Names of the scene bodies the arm (or the held object) comes within the margin of at ``q``."""
        self.checks += 1
        self._set(q)
        cid = self.collider.client
        out = []
        for name, bid in self.collider.bodies.items():
            pts = p.getClosestPoints(self.robot, bid, distance=self.margin, physicsClientId=cid)
            if name == "table":
                pts = [c for c in pts if c[3] not in BASE_LINKS]
            hit = bool(pts)
            if not hit and self.held_body is not None:
                hit = bool(p.getClosestPoints(self.held_body, bid, distance=self.held_margin, physicsClientId=cid))
            if hit:
                out.append(name)
        return out

    def valid(self, q: Sequence[float]) -> bool:
        """Inside the joint limits and collision-free."""
        q = np.asarray(q, dtype=float)
        if np.any(q < self.arm.lower - 1e-6) or np.any(q > self.arm.upper + 1e-6):
            return False
        return not self.collisions(q)

    def segment_valid(self, a: Sequence[float], b: Sequence[float], *, step: float = 0.03) -> bool:
        """Every configuration on the straight joint-space segment ``a -> b`` (``step`` rad apart) is valid."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        n = max(1, math.ceil(float(np.max(np.abs(b - a))) / step))
        return all(self.valid(a + (b - a) * (i / n)) for i in range(n + 1))

    # -- planning -----------------------------------------------------------------------------

    def plan(
        self, q_start: Sequence[float], q_goal: Sequence[float], *, time_budget_s: float = 2.0, seed: int = 0
    ) -> list[np.ndarray]:
        """A collision-free joint path from ``q_start`` to ``q_goal`` (both included).

        Raises :class:`MotionError` ``collision`` when either end collides or no path is found within
        ``time_budget_s`` seconds of planning.
        """
        q_start, q_goal = np.asarray(q_start, dtype=float), np.asarray(q_goal, dtype=float)
        for label, q in (("start", q_start), ("goal", q_goal)):
            hits = self.collisions(q)
            if hits:
                raise MotionError(
                    ErrorCode.collision,
                    f"the {label} configuration of the motion touches {', '.join(hits)} "
                    f"(within {self.margin * 1000:.0f} mm); choose a pose clear of it",
                )
        if self.segment_valid(q_start, q_goal):
            return [q_start, q_goal]
        from ompl import base as ob
        from ompl import geometric as og

        _seed_ompl(seed)
        dim = len(q_start)
        space = ob.RealVectorStateSpace(dim)
        bounds = ob.RealVectorBounds(dim)
        for i in range(dim):
            bounds.setLow(i, float(self.arm.lower[i]))
            bounds.setHigh(i, float(self.arm.upper[i]))
        space.setBounds(bounds)
        attempts = 3
        for _attempt in range(attempts):
            ss = og.SimpleSetup(space)
            ss.setStateValidityChecker(lambda s: self.valid([s[i] for i in range(dim)]))
            start, goal = space.allocState(), space.allocState()
            for i in range(dim):
                start[i] = float(q_start[i])
                goal[i] = float(q_goal[i])
            ss.setStartAndGoalStates(start, goal)
            si = ss.getSpaceInformation()
            # motions are checked every RESOLUTION_RAD (Euclidean in joint space, so per joint too)
            si.setStateValidityCheckingResolution(RESOLUTION_RAD / space.getMaximumExtent())
            planner = og.RRTConnect(si)
            planner.setRange(0.4)
            ss.setPlanner(planner)
            solved = ss.solve(float(time_budget_s) / attempts)
            if not (solved and ss.haveExactSolutionPath()):
                continue
            ss.simplifySolution(0.3)
            path = ss.getSolutionPath()
            qs = [np.array([path.getState(k)[i] for i in range(dim)]) for k in range(path.getStateCount())]
            qs[0], qs[-1] = q_start, q_goal
            if all(self.segment_valid(a, b, step=RESOLUTION_RAD) for a, b in itertools.pairwise(qs)):
                return qs
        raise MotionError(
            ErrorCode.collision,
            f"RRT-Connect found no collision-free path in {time_budget_s:.1f} s ({self.checks} configurations "
            "checked); the goal may be walled in by fixtures or other objects",
        )


__all__ = ["MotionPlanner"]
