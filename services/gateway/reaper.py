"""The reaper: finds work nobody is doing any more and re-drives it, or ends its task clearly.

Runs in the gateway process on start-up and then every ``GATEWAY_REAPER_INTERVAL_S`` (one reaper at a time
across gateways, by a Redis lock). Modelled on what Celery (``acks_late`` + visibility timeout), RQ (the
started-job registry and its ``StartedJobRegistry.cleanup``) and arq (job leases) do, but per job and
short: a running job holds a lease that its worker's heartbeat renews (``GATEWAY_JOB_LEASE_S``), so an
orphan is noticed within one lease instead of a visibility timeout of the longest job.

Each pass:

1. enqueues the deferred jobs that are due (a job waiting for an executor slot or a service);
2. for every unfinished task: a ``running`` job whose lease lapsed (its worker died, or lost Redis and gave
   up) is enqueued again, unless it already ran ``max_runs`` times, then the task fails with
   ``service_unavailable`` and a message saying so; a ``queued`` job that the broker no longer holds (its
   message was lost with a Redis restart, or acked by a run that could not record its start) is enqueued
   again; a task with no unfinished job on two passes in a row (records half lost) fails; a task whose
   record is gone leaves the active set;
3. deletes executor episodes whose task is finished or unknown (no episode outlives its task).

Re-driving is safe because the runner is: terminal jobs are not rerun, a job with a live lease is not
started twice, successors are created once, executor steps are deduplicated by step id. A job re-driven
waits ``grace_s`` before the reaper considers it again.

Domain code: no Celery, no FastAPI (the broker look-up is a callable the Celery adapter provides).
"""

from __future__ import annotations

import logging
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field

from adaptpnp.contracts import ErrorCode, ErrorInfo, Job, Status, TaskResult
from services.common.clients import ServiceCallError
from services.gateway.jobs.recovery import REDIS_DOWN
from services.gateway.queue import JobQueue
from services.gateway.store import Store

log = logging.getLogger("adaptpnp.gateway.reaper")


@dataclass
class ReapReport:
    """What one pass did (ids), for logs and tests."""

    due: list[str] = field(default_factory=list)
    redriven: list[str] = field(default_factory=list)
    failed_tasks: list[str] = field(default_factory=list)
    forgotten_tasks: list[str] = field(default_factory=list)
    deleted_episodes: list[str] = field(default_factory=list)
    skipped: bool = False


class Reaper:
    """One reaper over a store and a queue.

    ``pending`` maps the job ids the broker still holds to ``"queued"`` (waiting in the queue) or ``"reserved"``
    (unacked: prefetched or being run by a worker, or held by a dead one); without it, queued jobs are never
    re-enqueued (only lapsed running ones). ``executor`` (an ``ExecutorClient``) lets
    it delete episodes of finished or lost tasks. ``grace_s``: seconds a freshly created or re-driven job is
    left alone.
    """

    def __init__(
        self,
        store: Store,
        queue: JobQueue,
        *,
        interval_s: float = 5.0,
        grace_s: float = 30.0,
        max_runs: int = 3,
        pending: Callable[[], dict[str, str]] | None = None,
        executor: object | None = None,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.store = store
        self.queue = queue
        self.interval_s = interval_s
        self.grace_s = grace_s
        self.max_runs = max_runs
        self.pending = pending
        self.executor = executor
        self.clock = clock
        self._suspects: set[str] = set()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- one pass -----------------------------------------------------------------------------------
    def run_once(self) -> ReapReport:
        """One pass (skipped when another reaper holds the lock)."""
        report = ReapReport()
        lock_key = f"{self.store.prefix}:reaper-lock"
        token = uuid.uuid4().hex
        if not self.store.r.set(lock_key, token, nx=True, px=max(100, int(self.interval_s * 900))):
            report.skipped = True
            return report
        for job_id in self.store.due_deferred(self.clock()):
            self.queue.enqueue(job_id)
            report.due.append(job_id)
        broker: dict[str, str] | None = None
        for task_id in self.store.active_task_ids():
            if self.pending is not None and broker is None:
                broker = self.pending()
            self._reap_task(task_id, broker, report)
        if self.executor is not None:
            self._reap_episodes(report)
        if report.redriven or report.failed_tasks or report.deleted_episodes:
            log.warning(
                "reaper: re-drove %d job(s), failed %d task(s), deleted %d episode(s)",
                len(report.redriven),
                len(report.failed_tasks),
                len(report.deleted_episodes),
            )
        return report

    def _age(self, job: Job) -> float:
        last = self.store.redriven_at(job.id)
        base = max(job.created_at.timestamp(), (job.started_at.timestamp() if job.started_at else 0.0), last or 0.0)
        return self.clock() - base

    def _reap_task(self, task_id: str, broker: dict[str, str] | None, report: ReapReport) -> None:
        task = self.store.get_task(task_id)
        if task is None or task.status.terminal:
            self.store.forget_active(task_id)
            report.forgotten_tasks.append(task_id)
            return
        live = [j for j in self.store.list_jobs(task_id) if not j.status.terminal]
        if not live:
            if task_id in self._suspects:
                self._fail(task_id, "its job records are gone (lost by Redis?) so nothing can carry it on", report)
            else:
                self._suspects.add(task_id)
            return
        self._suspects.discard(task_id)
        for job in live:
            if self.store.is_deferred(job.id) or self._age(job) < self.grace_s:
                continue
            where = broker.get(job.id) if broker is not None else None
            if where == "queued":
                continue  # its message waits in the queue
            if job.status is Status.running:
                # a reserved (unacked) message of a running job whose lease lapsed is its dead worker's: kombu
                # would restore it only after the visibility timeout, so it does not count
                if self.store.lease_alive(job.id):
                    continue
                if job.runs >= self.max_runs:
                    self._fail(
                        task_id,
                        f"its {job.kind.value} job {job.id} was started {job.runs} times and every run was lost "
                        "(the worker died or lost Redis before recording a result)",
                        report,
                    )
                    return
            elif broker is None:
                continue  # a queued job: without the broker's view it may simply be waiting its turn
            elif where == "reserved" and self._age(job) < 5 * self.grace_s:
                continue  # prefetched by a worker busy with another job (or held by a dead one: re-sent later)
            self.store.note_redriven(job.id, self.clock())
            self.queue.enqueue(job.id)
            report.redriven.append(job.id)
            log.warning("reaper: re-enqueued orphaned %s job %s of task %s", job.status.value, job.id, task_id)

    def _fail(self, task_id: str, why: str, report: ReapReport) -> None:
        message = f"task failed: {why}; resubmit it"
        error = ErrorInfo(code=ErrorCode.service_unavailable, message=message)
        self.store.fail_task(task_id, error, TaskResult(success=False, replans=0, message=message))
        self._suspects.discard(task_id)
        report.failed_tasks.append(task_id)
        log.warning("reaper: task %s %s", task_id, message)

    def _reap_episodes(self, report: ReapReport) -> None:
        try:
            leases = self.executor.list_episodes()  # type: ignore[attr-defined]
        except ServiceCallError as exc:
            log.info("reaper: cannot list executor episodes: %s", exc.error.message)
            return
        for lease in leases.episodes:
            if lease.idle_s < self.grace_s:
                continue
            task = self.store.get_task(lease.episode_id)
            if task is not None and not task.status.terminal:
                continue
            try:
                self.executor.delete_episode(lease.episode_id)  # type: ignore[attr-defined]
            except ServiceCallError as exc:
                log.info("reaper: cannot delete episode %s: %s", lease.episode_id, exc.error.message)
                continue
            report.deleted_episodes.append(lease.episode_id)

    # -- background thread ----------------------------------------------------------------------------
    def _loop(self) -> None:
        while True:
            try:
                self.run_once()
            except REDIS_DOWN as exc:
                log.info("reaper: Redis unavailable (%s); next pass in %.0f s", type(exc).__name__, self.interval_s)
            except Exception:  # the reaper must outlive any one bad record
                log.exception("reaper pass failed")
            if self._stop.wait(self.interval_s):
                return

    def start(self) -> None:
        """Run a pass now and then every ``interval_s`` in a daemon thread."""
        self._thread = threading.Thread(target=self._loop, name="gateway-reaper", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread (after its current pass)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
