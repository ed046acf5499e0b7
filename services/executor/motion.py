"""Collision-free joint-space motion planning for the Panda with pybullet-planning's RRT-Connect.

A :class:`MotionPlanner` holds a private pybullet client (a :class:`SceneCollider`) with static copies
of the table, the fixtures and the objects not in the hand, a kinematic copy of the Panda and, when
the hand holds an object, a copy of that object attached to the tool centre point by the grasp
transform. A joint configuration is valid when it is inside the joint limits and neither the arm
nor the held object comes closer than a margin to anything in the scene or to the arm's own links
up to the wrist (the arm's base links may rest on the table; the wrist, hand and fingers may touch the
held object).

:meth:`MotionPlanner.plan` first tries the straight joint-space segment; when that collides it runs
RRT-Connect (``pybullet_planning.motion_planners.rrt_connect``, pure Python over this module's
sampler, extension and collision functions, so no pybullet global client is involved) for at most
``MAX_ITERATIONS`` iterations (and the time budget), shortcuts the path and checks every segment
densely again. It raises :class:`MotionError` ``collision`` with the colliding bodies when the start
or goal is in collision or no path was found.

Planning is reproducible: the samples come from a numpy generator seeded by the call's ``seed`` and
the planner stops after a number of iterations, not after a wall-clock time (the time budget only
guards against a runaway search, which then fails anyway). OMPL's Python bindings were tried first;
they draw from a process-wide random generator, so two runs of the same episode in different
processes planned different paths.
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
from adaptpnp.grasping import SceneCollider
from services.executor.arm import PANDA_URDF, Arm, MotionError

#: Joint-space resolution at which motions are checked for collisions, radians.
RESOLUTION_RAD = 0.015
#: RRT-Connect iterations (each one sample and two greedy extensions) before giving up.
MAX_ITERATIONS = 600
#: Arm links allowed to touch the table (the base and the first links stand on or beside it).
BASE_LINKS = (-1, 0, 1)
#: Arm links the held object must keep clear of (``panda_link0`` .. ``panda_link6``; the wrist, hand and
#: fingers next to the grasp are excluded). Without this check a detour over the base swept a carried
#: book into the shoulder, which pried it out of the fingers and blew up the contact solver.
SELF_LINKS = (-1, 0, 1, 2, 3, 4, 5)
#: Name reported when the held object would touch the arm itself.
SELF_NAME = "the arm itself"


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
        if self.held_body is not None:
            for link in SELF_LINKS:
                if p.getClosestPoints(
                    self.held_body, self.robot, distance=self.held_margin, linkIndexB=link, physicsClientId=cid
                ):
                    out.append(SELF_NAME)
                    break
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

    def _shortcut(self, path: list[np.ndarray], rng: np.random.Generator, tries: int = 60) -> list[np.ndarray]:
        """Seeded random shortcutting: replace a stretch by a straight segment wherever that is collision-free."""
        # the raw tree path has a node every RESOLUTION_RAD: thin it greedily to its corners first
        thin, i = [path[0]], 0
        while i < len(path) - 1:
            j = min(len(path) - 1, i + 64)
            while j > i + 1 and not self.segment_valid(path[i], path[j], step=RESOLUTION_RAD):
                j = max(i + 1, j - 8)
            thin.append(path[j])
            i = j
        path = thin
        for _ in range(tries):
            if len(path) <= 2:
                break
            i, j = sorted(rng.choice(len(path), size=2, replace=False))
            if j - i < 2:
                continue
            if self.segment_valid(path[i], path[j], step=RESOLUTION_RAD):
                path = path[: i + 1] + path[j:]
        return path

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
        from pybullet_planning.motion_planners.rrt_connect import rrt_connect

        rng = np.random.default_rng([int(seed), 0x5EED])
        lower, upper = self.arm.lower, self.arm.upper

        def extend(a: Sequence[float], b: Sequence[float]) -> list[np.ndarray]:
            a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
            n = max(1, math.ceil(float(np.max(np.abs(b - a))) / RESOLUTION_RAD))
            return [a + (b - a) * (i / n) for i in range(1, n + 1)]

        raw = rrt_connect(
            tuple(q_start),
            tuple(q_goal),
            distance_fn=lambda a, b: float(np.linalg.norm(np.subtract(a, b))),
            sample_fn=lambda: rng.uniform(lower, upper),
            extend_fn=extend,
            collision_fn=lambda q: not self.valid(q),
            max_iterations=MAX_ITERATIONS,
            max_time=float(time_budget_s),
        )
        if raw is not None:
            qs = self._shortcut([np.asarray(q, dtype=float) for q in raw], rng)
            qs[0], qs[-1] = q_start, q_goal
            if all(self.segment_valid(a, b, step=RESOLUTION_RAD) for a, b in itertools.pairwise(qs)):
                return qs
        raise MotionError(
            ErrorCode.collision,
            f"RRT-Connect found no collision-free path in {MAX_ITERATIONS} iterations or {time_budget_s:.1f} s "
            f"({self.checks} configurations checked); the goal may be walled in by fixtures or other objects",
        )


__all__ = ["MotionPlanner"]
