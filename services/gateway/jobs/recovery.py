"""How a job survives what goes away under it: Redis blips, busy or starting services, lost episodes.

- :func:`retry_redis` runs a store call again, with exponential backoff and full jitter, while Redis
  answers connection or timeout errors, up to a bounded total wait; then the error propagates (the job's
  lease lapses and the reaper re-drives it).
- :class:`Heartbeat` renews a running job's lease in a daemon thread (every third of the lease), so a job
  whose worker dies or loses Redis is seen orphaned within one lease.
- :class:`DeferPolicy` decides whether a transient failure (the executor's 429 "every episode slot is
  held", or ``service_unavailable`` after the client's own retries) puts the job back in the queue to try
  again later, and after how long; past ``max_wait_s`` of waiting the job fails with the error.
- :func:`recorded_scene` rebuilds a task's world as its records last saw it (the scene with every object
  at its pose in the last execution feedback), for an executor that lost the task's episode.

Domain code: no Celery, no FastAPI.
"""

from __future__ import annotations

import contextlib
import logging
import random
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import redis as redis_lib

from adaptpnp.contracts import ErrorCode, ExecutionFeedback, JobKind, SceneSpec
from services.common.clients import ServiceCallError
from services.gateway.store import Store

log = logging.getLogger("adaptpnp.gateway.recovery")

T = TypeVar("T")

#: Errors of a Redis that is down, restarting or unreachable.
REDIS_DOWN = (redis_lib.ConnectionError, redis_lib.TimeoutError, redis_lib.BusyLoadingError)


def backoff_s(attempt: int, *, base_s: float, cap_s: float, rng: random.Random | None = None) -> float:
    """Full-jitter exponential backoff: uniform in [0.5, 1] x min(cap, base x 2^attempt) seconds."""
    r = rng or random
    return min(cap_s, base_s * (2**attempt)) * (0.5 + 0.5 * r.random())


def retry_redis(
    call: Callable[[], T], *, what: str, max_wait_s: float = 60.0, sleep: Callable[[float], None] = time.sleep
) -> T:
    """``call()``, retried while Redis is down, for at most ``max_wait_s`` seconds of backoff in total."""
    waited = 0.0
    attempt = 0
    while True:
        try:
            return call()
        except REDIS_DOWN as exc:
            delay = backoff_s(attempt, base_s=0.2, cap_s=5.0)
            if waited + delay > max_wait_s:
                log.warning("%s: Redis still down after %.0f s (%s); giving up", what, waited, type(exc).__name__)
                raise
            log.info("%s: Redis unavailable (%s); retrying in %.1f s", what, type(exc).__name__, delay)
            sleep(delay)
            waited += delay
            attempt += 1


class Heartbeat:
    """Renews a job's lease every ``lease_s / 3`` seconds until stopped (a context manager)."""

    def __init__(self, store: Store, job_id: str, token: str, lease_s: float) -> None:
        self.store, self.job_id, self.token, self.lease_s = store, job_id, token, lease_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, name=f"lease-{job_id[:8]}", daemon=True)
        #: False once a renewal found the lease taken by another run (or lapsed).
        self.held = True

    def _beat(self) -> None:
        while not self._stop.wait(self.lease_s / 3):
            try:
                if not self.store.renew_lease(self.job_id, self.token, self.lease_s):
                    if self.held:
                        log.warning("job %s: its lease lapsed or was taken over; another run may redo it", self.job_id)
                    self.held = False
            except REDIS_DOWN as exc:
                log.info("job %s: cannot renew its lease (%s)", self.job_id, type(exc).__name__)

    def __enter__(self) -> Heartbeat:
        self._thread.start()
        return self

    def __exit__(self, *_: object) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        with contextlib.suppress(*REDIS_DOWN):  # else it lapses by itself
            self.store.drop_lease(self.job_id, self.token)


@dataclass
class DeferPolicy:
    """When a transient failure sends a job back to the queue, and for how long it may keep waiting.

    ``max_wait_s``: total seconds a job may wait over all its deferrals before it fails with the error;
    ``base_s``/``cap_s``: the backoff between tries (full jitter).
    """

    max_wait_s: float = 900.0
    base_s: float = 2.0
    cap_s: float = 30.0

    @staticmethod
    def transient(exc: ServiceCallError) -> bool:
        """A full executor (429) or a service that cannot be reached or says it is unavailable (503)."""
        return exc.status == 429 or (exc.status == 503 and exc.error.code is ErrorCode.service_unavailable)

    def delay(self, deferrals: int, waited_s: float) -> float | None:
        """Seconds until the next try, or None when the job has waited long enough."""
        if waited_s >= self.max_wait_s:
            return None
        return min(backoff_s(deferrals, base_s=self.base_s, cap_s=self.cap_s), max(0.5, self.max_wait_s - waited_s))


def episode_lost(exc: ServiceCallError) -> bool:
    """The executor answered 404 for the task's episode (it restarted, or evicted or deleted it)."""
    return exc.service == "executor" and exc.status == 404 and "no episode" in exc.error.message


def recorded_scene(store: Store, task_id: str, scene: SceneSpec) -> tuple[SceneSpec, int]:
    """The task's scene with each object at its pose in the last recorded execution feedback.

    Returns the scene and how many executed steps it reflects (0: the scene as submitted). The arm starts
    at home and holds nothing: a step that relied on a held object fails and the reflector replans.
    """
    last: ExecutionFeedback | None = None
    steps = 0
    for job in store.list_jobs(task_id):
        if job.kind is not JobKind.execute or not job.status.terminal:
            continue
        output = store.get_output(job.id)
        if output and output.get("feedback"):
            last = ExecutionFeedback.model_validate(output["feedback"])
            steps += 1
    if last is None:
        return scene, 0
    objects = [o.model_copy(update={"pose": last.object_poses.get(o.name, o.pose)}) for o in scene.objects]
    return scene.model_copy(update={"objects": objects}), steps
