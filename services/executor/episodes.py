"""Episodes: one execution environment per task, its executed steps, and the locks that keep it consistent.

- ``create`` is idempotent by id: an existing id returns the same episode untouched (the scene
  in the repeated request is not rebuilt nor compared).
- ``execute`` is idempotent by ``step_id``: a repeated id returns the stored feedback and moves
  nothing; a concurrent duplicate waits for the first and then gets its feedback.
- Each episode has its own lock: pybullet clients are not thread safe and FastAPI runs sync
  routes in a thread pool, so every touch of an episode's world is serialised.
- At most ``max_episodes`` live at once. With a ``lease_s`` (the service sets it), each use of an
  episode (create/observe/step) renews its lease for that many seconds; creating one more episode
  when all slots are taken evicts only an idle episode whose lease has lapsed (its task was
  abandoned), and otherwise fails with :class:`CapacityError` (HTTP 429 with ``Retry-After``): a live
  task's episode is never evicted, a new task waits for a slot. Without a lease (library use, tests)
  the least recently used idle episode is evicted. Busy episodes are never evicted.
- A closed episode's pybullet clients are disconnected and the freed heap is handed back to the
  operating system (``malloc_trim``), so the process's RSS returns near its baseline after a burst.

Nothing here imports FastAPI; the app maps the exceptions to HTTP answers.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from adaptpnp.contracts.common import ErrorCode, ErrorInfo, Pose
from adaptpnp.contracts.execution import EpisodeCreate, EpisodeInfo, EpisodeState, ExecutionFeedback, StepRequest
from adaptpnp.contracts.observation import Observation
from adaptpnp.contracts.scene import SceneSpec
from services.executor.driver import DRIVERS, Driver
from services.executor.skills.base import orientation_error, position_error

log = logging.getLogger("adaptpnp.executor")

#: Default cap on live episodes (each holds a pybullet world of a few MB).
DEFAULT_MAX_EPISODES = 8


class EpisodeNotFoundError(KeyError):
    """No live episode has this id (never created, deleted, or evicted)."""

    def __init__(self, episode_id: str) -> None:
        super().__init__(episode_id)
        self.episode_id = episode_id

    def __str__(self) -> str:
        return (
            f"no episode {self.episode_id!r}: it was never created, was deleted, or was evicted to make room; "
            "create it with POST /v1/episodes"
        )


class CapacityError(RuntimeError):
    """Every episode slot is held (busy, or idle with a live lease); nothing could be evicted.

    ``retry_after_s`` is when the earliest lease lapses (or a short wait when all are busy).
    """

    def __init__(self, message: str, retry_after_s: float = 5.0) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s


def _malloc_trim() -> None:
    """Return freed heap pages to the OS (glibc only; a no-op elsewhere)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.malloc_trim(0)
    except (OSError, AttributeError):  # not glibc
        pass


@dataclass
class Episode:
    """A live episode: its driver, the feedback of executed steps by ``step_id``, and its lock."""

    episode_id: str
    spec: SceneSpec
    seed: int
    driver: Driver
    lock: threading.Lock = field(default_factory=threading.Lock)
    feedback: dict[str, ExecutionFeedback] = field(default_factory=dict)
    last_used: float = field(default_factory=time.monotonic)
    closed: bool = False

    def info(self) -> EpisodeInfo:
        return EpisodeInfo(episode_id=self.episode_id, steps_executed=len(self.feedback), sim_time_s=self.driver.time_s)


def _errors(spec: SceneSpec, request: StepRequest, poses: dict[str, Pose]) -> tuple[float | None, float | None]:
    """Position (m) and symmetry-aware orientation (deg) error of the step's object to its sub-goal."""
    name = request.step.object
    if request.subgoal is None or name is None or name not in poses:
        return None, None
    pose = poses[name]
    err = orientation_error(spec.object(name), pose, request.subgoal)
    return position_error(pose, request.subgoal), math.degrees(err)


class EpisodeManager:
    """The executor's live episodes, keyed by id."""

    def __init__(
        self,
        *,
        max_episodes: int = DEFAULT_MAX_EPISODES,
        backend: str = "sim",
        driver_factory: Callable[[SceneSpec, int], Driver] | None = None,
        lease_s: float | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if max_episodes < 1:
            raise ValueError("max_episodes must be at least 1")
        if lease_s is not None and lease_s <= 0:
            raise ValueError("lease_s must be positive (or None: evict the least recently used idle episode)")
        if driver_factory is None:
            if backend not in DRIVERS:
                raise ValueError(f"unknown executor backend {backend!r}; known: {', '.join(sorted(DRIVERS))}")
            driver_factory = DRIVERS[backend]
        self.max_episodes = max_episodes
        self.lease_s = lease_s
        self._clock = clock
        self._factory = driver_factory
        self._episodes: dict[str, Episode] = {}
        self._lock = threading.Lock()  # guards the dict, never held while a step runs

    # -- lookup -------------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self._episodes)

    def ids(self) -> list[str]:
        """Ids of the live episodes, least recently used first."""
        with self._lock:
            return [e.episode_id for e in sorted(self._episodes.values(), key=lambda e: e.last_used)]

    def _get(self, episode_id: str) -> Episode:
        with self._lock:
            ep = self._episodes.get(episode_id)
            if ep is None:
                raise EpisodeNotFoundError(episode_id)
            ep.last_used = self._clock()
            return ep

    # -- operations ---------------------------------------------------------------------------

    def create(self, request: EpisodeCreate) -> tuple[EpisodeInfo, bool]:
        """Build the episode's scene, or return the existing one; ``(info, created)``."""
        with self._lock:
            existing = self._episodes.get(request.episode_id)
            if existing is not None:
                existing.last_used = self._clock()
            else:
                self._make_room()
                driver = self._factory(request.scene, request.seed)
                existing = Episode(request.episode_id, request.scene, request.seed, driver, last_used=self._clock())
                self._episodes[request.episode_id] = existing
                with existing.lock:
                    return existing.info(), True
        with existing.lock:
            self._check_open(existing)
            return existing.info(), False

    def _make_room(self) -> None:
        """Free one slot if all are taken (caller holds ``_lock``), or raise :class:`CapacityError`.

        Only idle episodes are evicted: with a lease, only those whose lease lapsed (oldest first);
        without one, the least recently used.
        """
        while len(self._episodes) >= self.max_episodes:
            now = self._clock()
            for ep in sorted(self._episodes.values(), key=lambda e: e.last_used):
                if self.lease_s is not None and now - ep.last_used < self.lease_s:
                    continue
                if ep.lock.acquire(blocking=False):
                    try:
                        del self._episodes[ep.episode_id]
                        log.info("evicted episode %s (idle %.0f s)", ep.episode_id, now - ep.last_used)
                        self._close(ep)
                    finally:
                        ep.lock.release()
                    break
            else:
                if self.lease_s is None:
                    raise CapacityError(
                        f"all {self.max_episodes} episode slots are executing steps; retry when one finishes, "
                        "or raise EXECUTOR_MAX_EPISODES"
                    )
                oldest = min(e.last_used for e in self._episodes.values())
                wait = max(1.0, min(30.0, oldest + self.lease_s - now))
                raise CapacityError(
                    f"all {self.max_episodes} episode slots hold live tasks (each episode's lease is "
                    f"{self.lease_s:g} s from its last use); retry after a task finishes and deletes its episode, "
                    "or raise EXECUTOR_MAX_EPISODES",
                    retry_after_s=wait,
                )

    def sweep(self) -> list[str]:
        """Close idle episodes whose lease lapsed (abandoned by their task); returns their ids."""
        if self.lease_s is None:
            return []
        with self._lock:
            now = self._clock()
            lapsed = [e for e in self._episodes.values() if now - e.last_used >= self.lease_s]
            closed = []
            for ep in lapsed:
                if ep.lock.acquire(blocking=False):
                    try:
                        del self._episodes[ep.episode_id]
                        self._close(ep)
                        closed.append(ep.episode_id)
                    finally:
                        ep.lock.release()
        if closed:
            log.info("closed %d episode(s) whose lease lapsed: %s", len(closed), ", ".join(closed))
        return closed

    def leases(self) -> list[tuple[str, float]]:
        """``(episode_id, idle seconds)`` of every live episode, least recently used first."""
        with self._lock:
            now = self._clock()
            return [
                (e.episode_id, now - e.last_used) for e in sorted(self._episodes.values(), key=lambda e: e.last_used)
            ]

    def info(self, episode_id: str) -> EpisodeInfo:
        """The episode's step count and simulated time."""
        ep = self._get(episode_id)
        with ep.lock:
            self._check_open(ep)
            return ep.info()

    def state(self, episode_id: str) -> EpisodeState:
        """The episode's object poses and grasp, read without rendering (waits for a running step, like observe)."""
        ep = self._get(episode_id)
        with ep.lock:
            self._check_open(ep)
            info = ep.info()
            return EpisodeState(
                episode_id=info.episode_id,
                steps_executed=info.steps_executed,
                sim_time_s=info.sim_time_s,
                object_poses=ep.driver.object_poses(),
                held=ep.driver.held(),
                description=ep.driver.description(),
            )

    def observation(self, episode_id: str, *, depth: bool = True) -> Observation:
        """Render an observation of the episode's world (never during a step: it waits for the lock)."""
        ep = self._get(episode_id)
        with ep.lock:
            self._check_open(ep)
            return ep.driver.observation(depth=depth)

    def execute(self, episode_id: str, request: StepRequest) -> ExecutionFeedback:
        """Run a step, or return the stored feedback of an already executed ``step_id``.

        Raises ``StepRequestError`` (from the driver) when the request cannot be executed as written.
        """
        ep = self._get(episode_id)
        with ep.lock:
            self._check_open(ep)
            stored = ep.feedback.get(request.step_id)
            if stored is not None:
                return stored
            ep.driver.validate(request)
            t0 = ep.driver.time_s
            seed = ep.seed * 1009 + len(ep.feedback)
            try:
                result = ep.driver.execute(request, seed=seed)
                error = (
                    None
                    if result.success
                    else ErrorInfo(code=result.code or ErrorCode.internal_error, message=result.message)
                )
                success, actions, lines = result.success, result.actions, result.log
            except Exception as exc:  # a bug in a skill must still leave a truthful record
                log.exception("step %s of episode %s crashed", request.step_id, episode_id)
                success, actions, lines = False, 0, []
                error = ErrorInfo(
                    code=ErrorCode.internal_error, message=f"the skill crashed: {type(exc).__name__}: {exc}"
                )
            poses = ep.driver.object_poses()
            pos_err, orn_err = _errors(ep.spec, request, poses)
            feedback = ExecutionFeedback(
                step_id=request.step_id,
                success=success,
                error=error,
                object_poses=poses,
                position_error_m=pos_err,
                orientation_error_deg=orn_err,
                actions=actions,
                sim_time_s=ep.driver.time_s - t0,
                log=lines[-50:],
                motion=getattr(ep.driver, "last_motion", None),  # the step's recorded motion, for replays
            )
            ep.feedback[request.step_id] = feedback
            ep.last_used = self._clock()  # a long step renews the lease from its end
            return feedback

    def delete(self, episode_id: str) -> None:
        """Close and forget an episode (waits for a running step to finish)."""
        with self._lock:
            ep = self._episodes.pop(episode_id, None)
        if ep is None:
            raise EpisodeNotFoundError(episode_id)
        with ep.lock:
            self._close(ep)

    def close(self) -> None:
        """Close every episode."""
        with self._lock:
            episodes = list(self._episodes.values())
            self._episodes.clear()
        for ep in episodes:
            with ep.lock:
                self._close(ep)

    # -- helpers ------------------------------------------------------------------------------

    @staticmethod
    def _close(ep: Episode) -> None:
        if not ep.closed:
            ep.closed = True
            ep.driver.close()
            ep.feedback.clear()
            _malloc_trim()

    @staticmethod
    def _check_open(ep: Episode) -> None:
        if ep.closed:
            raise EpisodeNotFoundError(ep.episode_id)
