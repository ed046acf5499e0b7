"""The job runner: runs one episode job by id and commits what its handler decided (top of the jobs package).

It dispatches by job kind (a ``sample`` job of a task with ``subgoals="keypoint"`` runs the keypoint
ablation), decides what follows a failed job (the reflector when it can help, else the end of the task),
and commits the outcome, its successors and the task update in one store transaction, then enqueues
the successors.

At-least-once safety: a job whose record is terminal is never run again (an executed step is never
re-sent), only its still-queued successors are enqueued again; a job found ``running`` is a redelivery
after a lost worker and runs again (its downstream calls are idempotent: same seed, same ``step_id``).

Errors from downstream services fail the job with their ``ErrorInfo``. Failures the reflector can reason
about (``adaptpnp.errors.REFLECTABLE``: skill errors, timeouts, no feasible sub-goal, an invalid plan or VLM
answer, a missed target) lead to a ``reflect`` job once the attempt has a plan, or when its plan job failed
(the reflect job then records the attempt without asking the reflector); any other error, a spent planning
budget and a crash of the gateway's own code end the task ``failed``.
"""

from __future__ import annotations

import logging
import time
import uuid
from collections.abc import Callable
from pathlib import Path

from adaptpnp.contracts import EpisodeCreate, ErrorCode, ErrorInfo, Job, JobKind, SceneSpec, Status, Task, TaskResult
from adaptpnp.contracts.plan import ModelUsage
from adaptpnp.errors import REFLECTABLE
from services.common.clients import Clients, ServiceCallError
from services.common.logging import bind
from services.common.metrics import observe_job, observe_task
from services.gateway.jobs.chain import new_job
from services.gateway.jobs.context import PLANNING_S_KEY, USAGE_KEY, JobContext, JobOutcome, PlanningBudgetError, failed
from services.gateway.jobs.execute import run_execute
from services.gateway.jobs.keypoint import run_keypoint
from services.gateway.jobs.plan import run_plan
from services.gateway.jobs.recovery import DeferPolicy, Heartbeat, episode_lost, recorded_scene, retry_redis
from services.gateway.jobs.reflect import run_reflect
from services.gateway.jobs.sample import run_sample
from services.gateway.jobs.select import run_select
from services.gateway.queue import JobQueue
from services.gateway.store import RecordsLostError, Store, TaskUpdate

log = logging.getLogger("adaptpnp.gateway.loop")


class _Deferred(Exception):  # noqa: N818  # control flow, not an error
    """The job went back to the queue (``job`` is its record)."""

    def __init__(self, job: Job) -> None:
        super().__init__(job.id)
        self.job = job


class JobRunner(JobContext):
    """Runs one episode job by id: loads its records, calls the services, commits the outcome.

    ``queue`` receives the successors; ``cleanup_episodes`` deletes the executor episode when the task ends;
    the other arguments are the :class:`JobContext`'s.
    """

    def __init__(
        self,
        store: Store,
        queue: JobQueue,
        clients: Clients,
        artifact_dir: str | Path,
        *,
        cleanup_episodes: bool = True,
        planning_budget_s: float | None = None,
        clock: Callable[[], float] = time.monotonic,
        lease_s: float = 30.0,
        defer: DeferPolicy | None = None,
        defer_via_store: bool = False,
        redis_retry_s: float = 60.0,
    ) -> None:
        super().__init__(store, clients, artifact_dir, planning_budget_s=planning_budget_s, clock=clock)
        self.queue = queue
        self.cleanup_episodes = cleanup_episodes
        #: Seconds a running job's lease lasts unless its heartbeat renews it.
        self.lease_s = lease_s
        #: When a transient failure sends the job back to the queue (None: never; it fails at once).
        self.defer = defer
        #: True: a deferred job waits in the store's deferred set and the reaper enqueues it when due
        #: (distributed mode); False: the runner sleeps the delay and enqueues it itself (inline queues).
        self.defer_via_store = defer_via_store
        #: Seconds of backoff a store call may spend waiting for Redis to come back.
        self.redis_retry_s = redis_retry_s

    def run(self, job_id: str) -> Job | None:
        """Run the job ``job_id`` (at-least-once safe); returns its record afterwards, None if unknown.

        Every log line of the job's work carries its task id, job id, attempt and step (``services.common.logging``).
        """
        known = self.store.get_job(job_id)
        if known is None:
            return self._run(job_id)
        with bind(task_id=known.task_id, job_id=job_id, attempt=known.attempt, step=known.step_index):
            return self._run(job_id)

    def _run(self, job_id: str) -> Job | None:
        job = retry_redis(lambda: self.store.get_job(job_id), what=f"job {job_id}", max_wait_s=self.redis_retry_s)
        if job is None:
            log.warning("job %s is unknown; dropping it", job_id)
            return None
        if job.status.terminal:
            # Already done: a redelivery. Make sure its successors were enqueued (a crash may have
            # happened between the commit and the enqueue), run nothing.
            for succ in self.store.successors(job_id):
                if succ.status is Status.queued:
                    self.queue.enqueue(succ.id)
            return job
        token = uuid.uuid4().hex
        started = retry_redis(
            lambda: self.store.start_job(job_id, lease_token=token, lease_s=self.lease_s),
            what=f"start job {job_id}",
            max_wait_s=self.redis_retry_s,
        )
        if started is None:
            return self.store.get_job(job_id)
        with Heartbeat(self.store, job_id, token, self.lease_s):
            return self._run_started(started)

    def _run_started(self, started: Job) -> Job | None:
        """Run a started job (lease held), commit its outcome (retried while Redis is down), enqueue what follows."""
        job_id = started.id
        task = self.store.require_task(started.task_id)
        scene = self.store.get_scene(started.task_id)
        self._local.planning_s = 0.0
        self._local.usage = {}
        try:
            if scene is None:
                raise RuntimeError(f"task {task.id} has no scene record")
            outcome = self._dispatch_recovering(started, task, scene)
        except _Deferred as deferred:
            return deferred.job
        except PlanningBudgetError as exc:
            log.info("job %s (%s): %s", job_id, started.kind.value, exc)
            outcome = self._end_task(started, task, exc.error, JobOutcome(Status.failed, error=exc.error))
        except ServiceCallError as exc:
            log.info("job %s (%s) failed: %s", job_id, started.kind.value, exc)
            outcome = self._after_failure(
                started, task, failed(exc.error, summary={"service": exc.service, "status": exc.status})
            )
        except Exception as exc:
            log.exception("job %s (%s) crashed", job_id, started.kind.value)
            error = ErrorInfo(
                code=ErrorCode.internal_error,
                message=f"the gateway's {started.kind.value} job crashed: {type(exc).__name__}: {exc}",
            )
            outcome = self._end_task(started, task, error, JobOutcome(Status.failed, error=error))
        if self._local.planning_s > 0.0:
            outcome.summary[PLANNING_S_KEY] = round(self._local.planning_s, 4)
        if "deferrals" in started.summary:  # how often it waited for a slot or a service
            outcome.summary.setdefault("deferrals", started.summary["deferrals"])
        if self._local.usage:
            outcome.summary[USAGE_KEY] = dict(self._local.usage)
        self._add_usage(started, outcome)
        try:
            result = retry_redis(
                lambda: self.store.finish_job(
                    job_id,
                    status=outcome.status,
                    summary=outcome.summary,
                    error=outcome.error,
                    output=outcome.output,
                    successors=outcome.successors,
                    task_update=outcome.task_update,
                    progress=outcome.progress,
                ),
                what=f"commit job {job_id}",
                max_wait_s=self.redis_retry_s,
            )
        except RecordsLostError as exc:
            # Redis came back without the task (no persistence): nothing can be recorded; free the episode.
            log.warning("job %s: %s; deleting the task's executor episode", job_id, exc)
            self._cleanup(task)
            return None
        for succ_id in result.enqueue:
            self.queue.enqueue(succ_id)
        if result.applied:
            observe_job(result.job)
            log.info(
                "%s job %s",
                started.kind.value,
                result.job.status.value,
                extra={"kind": started.kind.value, "status": result.job.status.value},
            )
        if result.applied and result.task is not None and result.task.status.terminal:
            observe_task(result.task)
            if result.task.options.record:
                self._record(result.task)
            self._cleanup(result.task)
        return result.job

    def _dispatch_recovering(self, job: Job, task: Task, scene: SceneSpec) -> JobOutcome:
        """:meth:`_dispatch`, recreating a lost executor episode once and deferring transient failures."""
        try:
            try:
                return self._dispatch(job, task, scene)
            except ServiceCallError as exc:
                if not episode_lost(exc):
                    raise
                self._recreate_episode(job, task, scene)
                return self._dispatch(job, task, scene)
        except ServiceCallError as exc:
            if self.defer is None or not self.defer.transient(exc):
                raise
            deferred = self._defer(job, exc)
            if deferred is None:
                raise
            raise _Deferred(deferred) from exc

    def _recreate_episode(self, job: Job, task: Task, scene: SceneSpec) -> None:
        """Create the task's episode again, its objects where the last recorded step left them."""
        world, steps = recorded_scene(self.store, task.id, scene)
        log.warning(
            "job %s: the executor lost episode %s; recreating it from the records (%d executed step(s))",
            job.id,
            task.id,
            steps,
        )
        self.clients.executor.create_episode(EpisodeCreate(episode_id=task.id, scene=world, seed=task.seed))
        self.store.add_event(
            task.id,
            "task.progress",
            job_id=job.id,
            data={"message": f"the executor lost the episode; recreated it as recorded after {steps} step(s)"},
        )

    def _defer(self, job: Job, exc: ServiceCallError) -> Job | None:
        """Send the job back to the queue to try again later; None when it has waited long enough."""
        assert self.defer is not None
        since = job.summary.get("waiting_since")
        waited = 0.0 if since is None else max(0.0, time.time() - float(since))
        delay = self.defer.delay(int(job.summary.get("deferrals", 0)), waited)
        if delay is None:
            return None
        reason = f"{exc.service} {exc.status}: {exc.error.message}"
        log.info("job %s deferred %.1f s: %s", job.id, delay, reason)
        deferred = self.store.defer_job(job.id, delay_s=delay, reason=reason, waited_s=waited)
        if deferred is not None and not self.defer_via_store:
            time.sleep(delay)
            self.queue.enqueue(job.id)
        return deferred

    def _dispatch(self, job: Job, task: Task, scene: SceneSpec) -> JobOutcome:
        """Run the job kind's handler; a failed outcome gets its successor or task update here."""
        sample = run_keypoint if task.options.subgoals == "keypoint" else run_sample
        handlers = {
            JobKind.plan: run_plan,
            JobKind.sample: sample,
            JobKind.select: run_select,
            JobKind.execute: run_execute,
            JobKind.reflect: run_reflect,
        }
        outcome = handlers[job.kind](self, job, task, scene)
        if outcome.status is Status.failed:
            return self._after_failure(job, task, outcome)
        return outcome

    def _record(self, task: Task) -> None:
        """The task's Rerun recording (option ``record``): ``<artifact_dir>/<task_id>/task.rrd``; never fails a task."""
        from services.gateway.dashboard.rerun_export import write_rrd

        try:
            path = write_rrd(self.store, task.id, self.artifact_dir, self.artifact_dir / task.id / "task.rrd")
        except Exception as exc:  # a missing optional extra or a bad record: the task's outcome stands
            log.warning("no Rerun recording of task %s: %s: %s", task.id, type(exc).__name__, exc)
            return
        log.info("wrote the Rerun recording %s", path)

    def _cleanup(self, task: Task) -> None:
        if not self.cleanup_episodes:
            return
        try:
            self.clients.executor.delete_episode(task.id)
        except ServiceCallError as exc:
            log.info("could not delete executor episode %s: %s", task.id, exc)

    def _after_failure(self, job: Job, task: Task, outcome: JobOutcome) -> JobOutcome:
        """A failed job: reflect on it when the reflector can help and a plan exists, else end the task."""
        error = outcome.error
        assert error is not None
        reflectable = (
            job.kind is not JobKind.reflect
            and error.code in REFLECTABLE
            and (
                self.plan_of(job.task_id, job.attempt) is not None
                or (outcome.output or {}).get("plan")
                or job.kind is JobKind.plan  # no usable plan (an invalid VLM answer): the attempt is spent, recorded
            )
        )
        if reflectable:
            where = f"step {job.step_index}" if job.step_index is not None else "planning"
            outcome.progress.append(f"attempt {job.attempt}: {where} failed ({error.code.value}): {error.message}")
            outcome.successors.append(new_job(task.id, JobKind.reflect, job.attempt, parent_id=job.id))
            return outcome
        return self._end_task(job, task, error, outcome)

    def _add_usage(self, job: Job, outcome: JobOutcome) -> None:
        """A task result's model usage: the sum over the task's jobs' summaries (this one included)."""
        update = outcome.task_update
        if update is None or update.result is None:
            return
        total: dict[str, int] = {}
        summaries = [j.summary for j in self.store.list_jobs(job.task_id) if j.id != job.id] + [outcome.summary]
        for summary in summaries:
            for k, v in (summary.get(USAGE_KEY) or {}).items():
                total[k] = total.get(k, 0) + int(v)
        if total:
            update.result = update.result.model_copy(update={"usage": ModelUsage(**total)})

    def _end_task(self, job: Job, task: Task, error: ErrorInfo, outcome: JobOutcome) -> JobOutcome:
        message = f"task failed in attempt {job.attempt} ({job.kind.value} job): {error.code.value}: {error.message}"
        outcome.task_update = TaskUpdate(
            status=Status.failed,
            error=error,
            result=TaskResult(success=False, replans=job.attempt, message=message),
            message=message,
        )
        return outcome
