"""Rollouts of end-effector poke sequences: the predictive model of the MPPI baseline (``POST /v1/rollouts``).

Each sequence of :class:`~adaptpnp.contracts.rollouts.PokeAction` starts from the request's object poses in a
pybullet world of the scene plus a pusher: the Panda's closed fingers and its hand above them as two boxes (from the
arm's collision geometry with the hand pointing down, :mod:`adaptpnp.contracts.rollouts`), held by a fixed
constraint whose pivot is moved along the stroke at the stroke speed every simulation step (a kinematic
fingertip that still feels contact forces up to :data:`PUSHER_MAX_FORCE_N`). A poke whose start overlaps a body
is ``blocked`` (the executor's fingertips would land on it) and moves nothing. After each stroke the pusher is
withdrawn and the world simulated ``settle_s`` more seconds; every object's pose is then recorded. A
:class:`~adaptpnp.contracts.rollouts.RelativePoke` is placed at its object's pose when it starts: the start poses
for a sequence's first poke, the simulated poses after the previous poke for the others.

The rollout worlds live in their own per-process cache (:data:`ROLLOUT_WORLDS`), never in the sampler's
:data:`services.twin.world_cache.WORLDS`: the pusher body would change the sampler's broadphase and with it its
bit-identical outcomes. Between sequences the world is reset like the sampler's (:meth:`TwinWorld.place_all`:
parked, contact manifolds dropped, placed again), so a sequence's outcome does not depend on the chunk or
process that simulates it.

Units of work are chunks of sequence ids (:func:`simulate_chunk`), run in this process (:class:`InlineRolloutRunner`)
or fanned out as Celery tasks by ``services.twin.worker.CeleryRunner.run_rollouts``, as the sub-goal sampler's
chunks are.
"""

from __future__ import annotations

import hashlib
import math
import os
import threading
import time
from collections.abc import Sequence
from typing import Protocol

import pybullet as p
from pydantic import BaseModel, Field

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.rollouts import PokeAction, RelativePoke, RolloutOutcome, RolloutRequest, RolloutResult
from adaptpnp.contracts.scene import SceneSpec
from adaptpnp.geometry import quat_from_yaw
from services.twin.settle import TwinWorld
from services.twin.types import TwinError
from services.twin.world_cache import WorldLRU

#: Largest force the pusher's constraint applies, newtons (a Panda pushing hard; jammed objects stop it).
PUSHER_MAX_FORCE_N = 200.0
#: Mass of the pusher body, kg (held by its constraint: gravity does not pull it down).
PUSHER_MASS_KG = 1.0
#: Overlap (metres) at a poke's start beyond which it counts as blocked.
BLOCKED_PENETRATION_M = 0.001
_PARK = (0.0, 0.0, -500.0)

#: The pusher of a request: the fingers' half extents, the hand's (or None) and the hand's height above the tips.
PusherGeometry = tuple[tuple[float, float, float], tuple[float, float, float] | None, float]


def pusher_geometry(request: RolloutRequest) -> PusherGeometry:
    """The pusher a request asks for, as plain floats (the rollout world cache's key)."""
    fingers = tuple(float(v) for v in request.pusher_half_extents)
    hand = tuple(float(v) for v in request.hand_half_extents) if request.hand_half_extents is not None else None
    return fingers, hand, float(request.hand_above_tip_m)  # type: ignore[return-value]


class RolloutChunk(BaseModel):
    """The outcomes of one chunk of sequence ids, and where and how long it ran."""

    outcomes: list[RolloutOutcome] = Field(description="One outcome per sequence id of the chunk, in order.")
    pid: int = Field(description="Process that simulated it.")
    elapsed_s: float = Field(description="Seconds simulating the chunk.")


class RolloutWorld:
    """A pybullet world of one scene with a kinematic pusher. Not thread-safe: hold :attr:`lock`."""

    def __init__(self, spec: SceneSpec, pusher: PusherGeometry) -> None:
        self.twin = TwinWorld(spec, sleeping=False)
        self.lock = threading.Lock()
        fingers, hand, above = pusher
        cid = self.twin.client
        # the body's origin is at the fingertips' bottom centre: the fingers' box above it, the hand's above them
        boxes = [(fingers, (0.0, 0.0, fingers[2]))]
        if hand is not None:
            boxes.append((hand, (0.0, 0.0, above + hand[2])))
        shape = p.createCollisionShapeArray(
            [p.GEOM_BOX] * len(boxes),
            halfExtents=[list(h) for h, _ in boxes],
            collisionFramePositions=[list(c) for _, c in boxes],
            physicsClientId=cid,
        )
        self.pusher = p.createMultiBody(PUSHER_MASS_KG, shape, -1, _PARK, physicsClientId=cid)
        p.changeDynamics(self.pusher, -1, lateralFriction=0.5, physicsClientId=cid)
        self.constraint = p.createConstraint(
            self.pusher, -1, -1, -1, p.JOINT_FIXED, (0, 0, 0), (0, 0, 0), _PARK, physicsClientId=cid
        )
        p.changeConstraint(self.constraint, _PARK, maxForce=PUSHER_MAX_FORCE_N, physicsClientId=cid)
        self.others = [*self.twin.static_ids, *self.twin.object_ids.values()]

    @property
    def client(self) -> int:
        return self.twin.client

    def close(self) -> None:
        self.twin.close()

    def _put_pusher(self, pos: Sequence[float], orn: Sequence[float]) -> None:
        cid = self.client
        p.resetBasePositionAndOrientation(self.pusher, pos, orn, physicsClientId=cid)
        p.resetBaseVelocity(self.pusher, (0, 0, 0), (0, 0, 0), physicsClientId=cid)
        p.changeConstraint(self.constraint, pos, orn, maxForce=PUSHER_MAX_FORCE_N, physicsClientId=cid)

    def _blocked(self) -> bool:
        cid = self.client
        return any(
            -float(pt[8]) > BLOCKED_PENETRATION_M
            for other in self.others
            for pt in p.getClosestPoints(self.pusher, other, distance=0.0, physicsClientId=cid)
        )

    def poke(self, action: PokeAction, speed: float, settle_s: float) -> bool:
        """Simulate one stroke and the settling after it; False (nothing moved) when its start was blocked."""
        cid = self.client
        dt = self.twin.world.time_step
        orn = quat_from_yaw(action.heading)
        z = action.tip_z
        x, y = action.start
        self._put_pusher((x, y, z), orn)
        if self._blocked():
            self._put_pusher(_PARK, (0, 0, 0, 1))
            return False
        ux, uy = math.cos(action.heading), math.sin(action.heading)
        n = max(1, math.ceil(action.length / (speed * dt)))
        step = action.length / n
        for i in range(1, n + 1):
            pivot = (x + ux * step * i, y + uy * step * i, z)
            p.changeConstraint(self.constraint, pivot, orn, maxForce=PUSHER_MAX_FORCE_N, physicsClientId=cid)
            p.stepSimulation(physicsClientId=cid)
        self._put_pusher(_PARK, (0, 0, 0, 1))
        for _ in range(round(settle_s / dt)):
            p.stepSimulation(physicsClientId=cid)
        return True

    def rollout(
        self,
        sequence_id: int,
        start: dict[str, Pose],
        actions: Sequence[PokeAction | RelativePoke],
        request: RolloutRequest,
    ) -> RolloutOutcome:
        """One sequence from the start poses: the poses after each poke, which were blocked, the strokes made."""
        self._put_pusher(_PARK, (0, 0, 0, 1))
        self.twin.place_all({n: pose.as_tuple() for n, pose in start.items()})
        poses: list[dict[str, Pose]] = []
        blocked: list[bool] = []
        strokes: list[PokeAction] = []
        current = start
        for action in actions:
            stroke = action.resolve(request.scene, current) if isinstance(action, RelativePoke) else action
            strokes.append(stroke)
            blocked.append(not self.poke(stroke, request.speed_mps, request.settle_s))
            current = self.twin.world.object_poses()
            poses.append(current)
        return RolloutOutcome(sequence_id=sequence_id, poses=poses, blocked=blocked, actions=strokes)


class RolloutWorldCache(WorldLRU[RolloutWorld]):
    """Per-process LRU of :class:`RolloutWorld` keyed by the scene and the pusher's size."""

    def __init__(self, maxsize: int = 2) -> None:
        super().__init__(maxsize)

    def get(self, spec: SceneSpec, pusher: PusherGeometry) -> RolloutWorld:
        """The rollout world of ``spec`` with ``pusher``, built on first use."""
        key = hashlib.sha256((spec.model_dump_json() + repr(pusher)).encode()).hexdigest()
        return self.get_or_build(key, lambda: RolloutWorld(spec, pusher))


#: The process's rollout worlds (each Celery worker process and the HTTP process has its own).
ROLLOUT_WORLDS = RolloutWorldCache()


def validate_rollouts(request: RolloutRequest) -> None:
    """``invalid_request`` for poses of objects, or relative pokes at objects, the scene does not have."""
    known = {o.name for o in request.scene.objects}
    unknown = sorted(set(request.object_poses) - known)
    if unknown:
        raise TwinError(
            ErrorCode.invalid_request,
            f"object_poses names unknown object(s) {', '.join(unknown)}; movable objects: {', '.join(sorted(known))}",
        )
    anchors = {a.object for seq in request.sequences for a in seq if isinstance(a, RelativePoke)}
    if anchors - known:
        raise TwinError(
            ErrorCode.invalid_request,
            f"relative pokes name unknown object(s) {', '.join(sorted(anchors - known))}; "
            f"movable objects: {', '.join(sorted(known))}",
        )


def simulate_chunk(
    request: RolloutRequest, sequence_ids: Sequence[int], *, cache: RolloutWorldCache | None = None
) -> RolloutChunk:
    """Roll out the sequences ``sequence_ids`` of a request (the unit of work of a worker)."""
    t0 = time.perf_counter()
    validate_rollouts(request)
    start = {o.name: request.object_poses.get(o.name, o.pose) for o in request.scene.objects}
    world = (cache if cache is not None else ROLLOUT_WORLDS).get(request.scene, pusher_geometry(request))
    with world.lock:
        outcomes = [world.rollout(i, start, request.sequences[i], request) for i in sequence_ids]
    return RolloutChunk(outcomes=outcomes, pid=os.getpid(), elapsed_s=time.perf_counter() - t0)


class RolloutRunner(Protocol):
    """Runs chunks of a rollout request somewhere; one :class:`RolloutChunk` per chunk, in order."""

    def run_rollouts(self, request: RolloutRequest, chunks: list[list[int]]) -> list[RolloutChunk]: ...


class InlineRolloutRunner:
    """Simulates the chunks one after the other in this process, through the same JSON round trip as Celery."""

    def __init__(self, cache: RolloutWorldCache | None = None) -> None:
        self.cache = cache

    def run_rollouts(self, request: RolloutRequest, chunks: list[list[int]]) -> list[RolloutChunk]:
        return [
            RolloutChunk.model_validate_json(simulate_chunk(request, ids, cache=self.cache).model_dump_json())
            for ids in chunks
        ]


def rollout_all(request: RolloutRequest, runner: RolloutRunner | None = None) -> RolloutResult:
    """Validate, chunk, run and merge: every sequence rolled out exactly once, results in request order."""
    t0 = time.perf_counter()
    validate_rollouts(request)
    n = len(request.sequences)
    chunks = [list(range(i, min(i + request.chunk_size, n))) for i in range(0, n, request.chunk_size)]
    results = (runner or InlineRolloutRunner()).run_rollouts(request, chunks)
    seen: dict[int, RolloutOutcome] = {}
    for chunk in results:
        for outcome in chunk.outcomes:
            seen.setdefault(outcome.sequence_id, outcome)
    missing = sorted(set(range(n)) - set(seen))
    if missing or len(seen) != n:
        raise TwinError(
            ErrorCode.internal_error, f"rollout chunks did not cover the {n} sequences (missing: {missing[:10]})"
        )
    return RolloutResult(
        outcomes=[seen[i] for i in range(n)],
        chunks=len(chunks),
        workers=sorted({c.pid for c in results}),
        sim_elapsed_s=sum(c.elapsed_s for c in results),
        elapsed_s=time.perf_counter() - t0,
    )
