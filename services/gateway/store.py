"""Task, job and event records in Redis (domain code: no FastAPI, no Celery).

Works on any ``redis.Redis``-compatible client (a real server or ``fakeredis.FakeRedis``; the same
code path). Every write that touches more than one key runs in one ``WATCH``/``MULTI``/``EXEC``
transaction, so a crash or a concurrent writer never leaves a record half-written, and a job's
successors are created at most once however often the job is redelivered.

Keys, all under the configured prefix ``P``:

=================================  ===========================================================
``P:task:<id>``                    the :class:`Task` record (JSON)
``P:task:<id>:scene``              the task's :class:`SceneSpec` (JSON)
``P:task:<id>:jobs``               list of the task's job ids, in creation order
``P:task:<id>:events``             Redis Stream of the task's events (field ``event``: JSON)
``P:job:<id>``                     the :class:`Job` record (JSON)
``P:job:<id>:output``              the job's full output for its successors (JSON, expires)
``P:idem:<sha256(key)>``           an Idempotency-Key: ``{"task_id", "body_hash"}`` (expires)
``P:active``                       set of the ids of tasks not finished yet (the reaper's work list)
``P:lease:<job_id>``               a running job's lease: its run token, expires unless renewed
``P:deferred``                     sorted set: job id -> when a deferred job is due (unix seconds)
``P:redriven``                     hash: job id -> when the reaper last re-enqueued it (unix seconds)
=================================  ===========================================================

Leases (like a visibility timeout per job, renewed by a heartbeat): a worker that starts a job
takes its lease; while the lease lives nobody else starts it; when the worker dies or loses Redis the
lease lapses and the reaper (:mod:`services.gateway.reaper`) re-drives the job.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any

import redis as redis_lib
from pydantic import BaseModel

from adaptpnp.contracts import ErrorInfo, Event, Job, SceneSpec, Status, Task, TaskResult

#: Task event types that end a task's event stream.
TERMINAL_TASK_EVENTS = frozenset({"task.succeeded", "task.failed", "task.cancelled"})
#: Cap on a task's event stream length (approximate trimming).
MAX_EVENTS_PER_TASK = 10_000


def utcnow() -> datetime:
    """The current time, timezone-aware UTC."""
    return datetime.now(UTC)


def _text(value: bytes | str) -> str:
    return value.decode() if isinstance(value, bytes) else value


def body_hash(payload: Any) -> str:
    """SHA-256 of a JSON-able payload in canonical form (sorted keys, no whitespace)."""
    canonical = json.dumps(payload, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(canonical.encode()).hexdigest()


class StoreError(Exception):
    """Base of the store's domain errors."""


class IdempotencyConflictError(StoreError):
    """An Idempotency-Key was reused with a different request body."""

    def __init__(self, task_id: str) -> None:
        super().__init__(
            f"this Idempotency-Key was already used for task {task_id} with a different request body; "
            "use a new key for a new request, or resend the identical body"
        )
        self.task_id = task_id


class RecordsLostError(StoreError):
    """A record that must exist is gone (Redis restarted without persistence, or a key was deleted)."""


class TaskNotFoundError(StoreError):
    """No task with that id."""

    def __init__(self, task_id: str) -> None:
        super().__init__(
            f"no task {task_id!r}: it never existed, or its records were lost (a Redis restart without "
            "persistence loses every task); create one with POST /v1/tasks"
        )
        self.task_id = task_id


class TaskFinishedError(StoreError):
    """The task already reached a terminal state."""

    def __init__(self, task: Task) -> None:
        super().__init__(f"task {task.id} already finished ({task.status.value}); nothing to cancel")
        self.task = task


@dataclass
class TaskUpdate:
    """Changes to a task that a job's completion applies in the same transaction.

    A terminal ``status`` is applied only if the task is not terminal yet (first writer wins).
    """

    status: Status | None = None
    result: TaskResult | None = None
    error: ErrorInfo | None = None
    message: str = ""


@dataclass
class FinishResult:
    """What :meth:`Store.finish_job` did."""

    job: Job
    #: Successor job ids that are (still) queued and should be enqueued now.
    enqueue: list[str] = field(default_factory=list)
    #: Whether this call changed the job (False when another run had already finished it).
    applied: bool = True
    #: The task after the transaction.
    task: Task | None = None


def _parse_events(reply: Any) -> list[Event]:
    events: list[Event] = []
    if not reply:
        return events
    entries = reply[0][1] if isinstance(reply, list) else next(iter(reply.values()))[0]
    for event_id, fields in entries:
        body = fields.get(b"event", fields.get("event"))
        events.append(Event(id=_text(event_id), **json.loads(body)))
    return events


class AsyncEventReader:
    """The event-stream reads of :class:`Store` over ``redis.asyncio``: a blocked read holds no thread.

    Server-sent event streams use it, so a hundred open streams cost the event loop nothing while they
    wait (a thread-pool read would hold one of the pool's threads per stream and starve the other routes).
    """

    def __init__(self, client: Any, prefix: str = "adaptpnp") -> None:
        self.r = client
        self.prefix = prefix

    async def get_task(self, task_id: str) -> Task | None:
        """The task record, or None."""
        raw = await self.r.get(f"{self.prefix}:task:{task_id}")
        return None if raw is None else Task.model_validate_json(raw)

    async def read_events(
        self, task_id: str, after: str = "0-0", *, block_ms: int | None = None, count: int = 200
    ) -> list[Event]:
        """As :meth:`Store.read_events`."""
        key = f"{self.prefix}:task:{task_id}:events"
        return _parse_events(await self.r.xread({key: after}, count=count, block=block_ms))

    async def close(self) -> None:
        await self.r.aclose()


class Store:
    """Redis-backed records of tasks, jobs, job outputs, events and idempotency keys."""

    def __init__(
        self,
        client: redis_lib.Redis,
        prefix: str = "adaptpnp",
        *,
        event_ttl_s: int = 7 * 24 * 3600,
        idempotency_ttl_s: int = 24 * 3600,
    ) -> None:
        self.r = client
        self.prefix = prefix
        self.event_ttl_s = event_ttl_s
        self.idempotency_ttl_s = idempotency_ttl_s

    # -- keys -------------------------------------------------------------------------------------
    def task_key(self, task_id: str) -> str:
        return f"{self.prefix}:task:{task_id}"

    def scene_key(self, task_id: str) -> str:
        return f"{self.prefix}:task:{task_id}:scene"

    def jobs_key(self, task_id: str) -> str:
        return f"{self.prefix}:task:{task_id}:jobs"

    def events_key(self, task_id: str) -> str:
        return f"{self.prefix}:task:{task_id}:events"

    def job_key(self, job_id: str) -> str:
        return f"{self.prefix}:job:{job_id}"

    def output_key(self, job_id: str) -> str:
        return f"{self.prefix}:job:{job_id}:output"

    def idempotency_key(self, key: str) -> str:
        return f"{self.prefix}:idem:{hashlib.sha256(key.encode()).hexdigest()}"

    @property
    def active_key(self) -> str:
        return f"{self.prefix}:active"

    def lease_key(self, job_id: str) -> str:
        return f"{self.prefix}:lease:{job_id}"

    @property
    def deferred_key(self) -> str:
        return f"{self.prefix}:deferred"

    @property
    def redriven_key(self) -> str:
        return f"{self.prefix}:redriven"

    # -- active tasks, leases, deferred jobs --------------------------------------------------------
    def active_task_ids(self) -> list[str]:
        """Ids of the tasks not finished yet (as the store knows them)."""
        return sorted(_text(v) for v in self.r.smembers(self.active_key))

    def count_active(self) -> int:
        """How many tasks are not finished yet."""
        return int(self.r.scard(self.active_key))

    def forget_active(self, task_id: str) -> None:
        """Drop a task from the active set (it finished, or its record is gone)."""
        self.r.srem(self.active_key, task_id)

    def renew_lease(self, job_id: str, token: str, lease_s: float) -> bool:
        """Extend the job's lease if ``token`` still holds it; False when it lapsed or another run took it."""
        key = self.lease_key(job_id)
        ms = max(1, int(lease_s * 1000))
        held = self.r.get(key)
        if held is None or _text(held) != token:
            return False
        return bool(self.r.pexpire(key, ms))

    def lease_alive(self, job_id: str) -> bool:
        """Whether some run holds the job's lease."""
        return bool(self.r.exists(self.lease_key(job_id)))

    def drop_lease(self, job_id: str, token: str) -> None:
        """Release the job's lease if ``token`` holds it."""
        key = self.lease_key(job_id)
        held = self.r.get(key)
        if held is not None and _text(held) == token:
            self.r.delete(key)

    def defer_job(self, job_id: str, *, delay_s: float, reason: str, waited_s: float) -> Job | None:
        """Put a running job back to ``queued``, due in ``delay_s`` (a slot or a service was not available).

        The job's summary keeps ``waiting_since`` (unix seconds of its first deferral) so the runner can bound
        the total wait; a ``job.deferred`` event says why. The reaper enqueues it when due.
        """
        job_key = self.job_key(job_id)

        def txn(pipe: Any) -> Job | None:
            job: Job | None = self._get_model(pipe, job_key, Job)
            if job is None or job.status.terminal:
                return None
            since = job.summary.get("waiting_since", time.time() - waited_s)
            summary = job.summary | {"waiting_since": since, "deferrals": int(job.summary.get("deferrals", 0)) + 1}
            job = job.model_copy(update={"status": Status.queued, "summary": summary})
            pipe.multi()
            pipe.set(job_key, job.model_dump_json())
            pipe.zadd(self.deferred_key, {job_id: time.time() + delay_s})
            pipe.delete(self.lease_key(job_id))
            data = self._job_event_data(job) | {"reason": reason, "retry_in_s": round(delay_s, 1)}
            self._xadd(pipe, job.task_id, "job.deferred", job.id, data)
            return job

        return self.r.transaction(txn, job_key, value_from_callable=True)

    def due_deferred(self, now: float | None = None) -> list[str]:
        """Deferred job ids now due, removed from the deferred set (the caller enqueues them)."""
        now = time.time() if now is None else now
        ids = [_text(v) for v in self.r.zrangebyscore(self.deferred_key, "-inf", now)]
        return [i for i in ids if self.r.zrem(self.deferred_key, i)]

    def is_deferred(self, job_id: str) -> bool:
        """Whether the job waits in the deferred set."""
        return self.r.zscore(self.deferred_key, job_id) is not None

    def note_redriven(self, job_id: str, now: float | None = None) -> None:
        """Remember when the reaper re-enqueued a job (so it waits a grace period before doing it again)."""
        self.r.hset(self.redriven_key, job_id, time.time() if now is None else now)

    def redriven_at(self, job_id: str) -> float | None:
        """When the reaper last re-enqueued the job (unix seconds), or None."""
        raw = self.r.hget(self.redriven_key, job_id)
        return None if raw is None else float(raw)

    def forget_redriven(self, job_ids: Iterable[str]) -> None:
        ids = list(job_ids)
        if ids:
            self.r.hdel(self.redriven_key, *ids)

    # -- reads ------------------------------------------------------------------------------------
    def _get_model(self, client: Any, key: str, model: type[BaseModel]) -> Any:
        raw = client.get(key)
        return None if raw is None else model.model_validate_json(raw)

    def get_task(self, task_id: str) -> Task | None:
        """The task record, or None."""
        return self._get_model(self.r, self.task_key(task_id), Task)

    def require_task(self, task_id: str) -> Task:
        """The task record; :class:`TaskNotFoundError` otherwise."""
        task = self.get_task(task_id)
        if task is None:
            raise TaskNotFoundError(task_id)
        return task

    def get_scene(self, task_id: str) -> SceneSpec | None:
        """The task's scene spec, or None."""
        return self._get_model(self.r, self.scene_key(task_id), SceneSpec)

    def get_job(self, job_id: str) -> Job | None:
        """The job record, or None."""
        return self._get_model(self.r, self.job_key(job_id), Job)

    def job_ids(self, task_id: str) -> list[str]:
        """The task's job ids in creation order."""
        return [_text(v) for v in self.r.lrange(self.jobs_key(task_id), 0, -1)]

    def list_jobs(self, task_id: str) -> list[Job]:
        """The task's jobs in creation order."""
        ids = self.job_ids(task_id)
        if not ids:
            return []
        raws = self.r.mget([self.job_key(i) for i in ids])
        return [Job.model_validate_json(raw) for raw in raws if raw is not None]

    def get_output(self, job_id: str) -> dict[str, Any] | None:
        """The job's stored output (what its successors read), or None."""
        raw = self.r.get(self.output_key(job_id))
        return None if raw is None else json.loads(raw)

    def successors(self, job_id: str) -> list[Job]:
        """Jobs whose parent is ``job_id``."""
        job = self.get_job(job_id)
        if job is None:
            return []
        return [j for j in self.list_jobs(job.task_id) if j.parent_id == job_id]

    # -- events -----------------------------------------------------------------------------------
    def _event_fields(self, task_id: str, type_: str, job_id: str | None, data: dict[str, Any] | None) -> dict:
        body = {"task_id": task_id, "type": type_, "time": utcnow().isoformat(), "job_id": job_id, "data": data or {}}
        return {"event": json.dumps(body, separators=(",", ":"), default=str)}

    def _xadd(self, pipe: Any, task_id: str, type_: str, job_id: str | None = None, data: dict | None = None) -> None:
        pipe.xadd(
            self.events_key(task_id),
            self._event_fields(task_id, type_, job_id, data),
            maxlen=MAX_EVENTS_PER_TASK,
            approximate=True,
        )

    def add_event(self, task_id: str, type_: str, *, job_id: str | None = None, data: dict | None = None) -> str:
        """Append one event (e.g. ``task.progress``) to the task's stream; returns its id."""
        event_id = self.r.xadd(
            self.events_key(task_id),
            self._event_fields(task_id, type_, job_id, data),
            maxlen=MAX_EVENTS_PER_TASK,
            approximate=True,
        )
        return _text(event_id)

    def read_events(
        self, task_id: str, after: str = "0-0", *, block_ms: int | None = None, count: int = 200
    ) -> list[Event]:
        """Events strictly after stream id ``after`` (``0-0``: from the start), oldest first.

        With ``block_ms`` waits up to that long for new events when there are none yet.
        """
        return _parse_events(self.r.xread({self.events_key(task_id): after}, count=count, block=block_ms))

    # -- writes -----------------------------------------------------------------------------------
    def create_task(
        self,
        task: Task,
        scene: SceneSpec,
        first_job: Job,
        *,
        idempotency_key: str | None = None,
        request_hash: str | None = None,
    ) -> tuple[str, bool]:
        """Write a task, its scene and its first job in one transaction; returns ``(task_id, created)``.

        With an ``idempotency_key``: if the key is known with the same ``request_hash`` the existing
        task id is returned and nothing is written (``created`` False); with a different hash
        :class:`IdempotencyConflictError` is raised.
        """
        idem = self.idempotency_key(idempotency_key) if idempotency_key is not None else None
        watch = [self.task_key(task.id)] + ([idem] if idem else [])

        def txn(pipe: Any) -> tuple[str, bool]:
            if idem is not None:
                raw = pipe.get(idem)
                if raw is not None:
                    known = json.loads(raw)
                    if known["body_hash"] != request_hash:
                        raise IdempotencyConflictError(known["task_id"])
                    return known["task_id"], False
            if pipe.exists(self.task_key(task.id)):
                raise StoreError(f"task {task.id} already exists")
            pipe.multi()
            if idem is not None:
                record = json.dumps({"task_id": task.id, "body_hash": request_hash})
                pipe.set(idem, record, nx=True, ex=self.idempotency_ttl_s)
            pipe.set(self.task_key(task.id), task.model_dump_json())
            pipe.set(self.scene_key(task.id), scene.model_dump_json())
            pipe.set(self.job_key(first_job.id), first_job.model_dump_json())
            pipe.rpush(self.jobs_key(task.id), first_job.id)
            pipe.sadd(self.active_key, task.id)
            self._xadd(pipe, task.id, "task.queued", data={"instruction": task.instruction})
            self._xadd(pipe, task.id, "job.queued", first_job.id, self._job_event_data(first_job))
            return task.id, True

        return self.r.transaction(txn, *watch, value_from_callable=True)

    @staticmethod
    def _job_event_data(job: Job) -> dict[str, Any]:
        data: dict[str, Any] = {"kind": job.kind.value, "attempt": job.attempt, "status": job.status.value}
        if job.step_index is not None:
            data["step_index"] = job.step_index
        if job.parent_id is not None:
            data["parent_id"] = job.parent_id
        return data

    def start_job(self, job_id: str, *, lease_token: str | None = None, lease_s: float = 30.0) -> Job | None:
        """Mark a job running (``runs`` + 1) and its task running; None when it should not run.

        Returns None (writing nothing) when the job is unknown or already terminal. When the task
        is already terminal (finished or cancelled) the job is marked ``cancelled`` and None is
        returned. A job found ``running`` is a redelivery after a lost worker and is started again,
        unless another run still holds its lease. With ``lease_token`` the job's lease is taken for
        ``lease_s`` seconds (renew it with :meth:`renew_lease`).
        """
        job_key = self.job_key(job_id)
        job0 = self.get_job(job_id)
        if job0 is None:
            return None
        task_key = self.task_key(job0.task_id)
        lease_key = self.lease_key(job_id)

        def txn(pipe: Any) -> Job | None:
            job: Job | None = self._get_model(pipe, job_key, Job)
            task: Task | None = self._get_model(pipe, task_key, Task)
            if job is None or task is None or job.status.terminal:
                return None
            if job.status is Status.running and pipe.exists(lease_key):
                return None  # another live run holds it
            now = utcnow()
            if task.status.terminal:
                job = job.model_copy(update={"status": Status.cancelled, "finished_at": now})
                pipe.multi()
                pipe.set(job_key, job.model_dump_json())
                self._xadd(pipe, task.id, "job.cancelled", job.id, self._job_event_data(job))
                return None
            job = job.model_copy(update={"status": Status.running, "started_at": now, "runs": job.runs + 1})
            task_changes: dict[str, Any] = {"updated_at": now}
            if job.kind.value == "plan":
                task_changes["attempt"] = job.attempt
            was_queued = task.status is Status.queued
            if was_queued:
                task_changes["status"] = Status.running
            task = task.model_copy(update=task_changes)
            pipe.multi()
            pipe.set(job_key, job.model_dump_json())
            pipe.set(task_key, task.model_dump_json())
            pipe.zrem(self.deferred_key, job_id)
            if lease_token is not None:
                pipe.set(lease_key, lease_token, px=max(1, int(lease_s * 1000)))
            if was_queued:
                self._xadd(pipe, task.id, "task.running")
            data = self._job_event_data(job) | {"runs": job.runs}
            self._xadd(pipe, task.id, "job.started", job.id, data)
            return job

        return self.r.transaction(txn, job_key, task_key, lease_key, value_from_callable=True)

    def finish_job(
        self,
        job_id: str,
        *,
        status: Status,
        summary: dict[str, Any] | None = None,
        error: ErrorInfo | None = None,
        output: dict[str, Any] | None = None,
        successors: Sequence[Job] = (),
        task_update: TaskUpdate | None = None,
        progress: Iterable[str] = (),
    ) -> FinishResult:
        """Finish a job and apply everything that follows from it in one transaction.

        Writes the job's terminal state, summary, error and output; creates each successor job
        that does not exist yet (ids are deterministic, so a redelivered job creates none twice);
        applies ``task_update``; appends ``task.progress`` events for ``progress`` and the job and
        task state events. If the job is already terminal (another run finished it) nothing is
        written and ``applied`` is False; in both cases ``enqueue`` lists successors still queued.
        """
        if not status.terminal:
            raise ValueError(f"finish_job needs a terminal status, not {status.value}")
        job0 = self.get_job(job_id)
        if job0 is None:
            raise RecordsLostError(f"no job {job_id!r}: its records are gone (Redis lost them?)")
        job_key = self.job_key(job_id)
        task_key = self.task_key(job0.task_id)
        succ_keys = [self.job_key(s.id) for s in successors]
        progress = list(progress)

        def txn(pipe: Any) -> FinishResult:
            job: Job = self._get_model(pipe, job_key, Job)
            task: Task = self._get_model(pipe, task_key, Task)
            if job is None or task is None:
                raise RecordsLostError(f"job {job_id!r} or its task {job0.task_id!r} is gone (Redis lost them?)")
            existing = [self._get_model(pipe, k, Job) for k in succ_keys]
            if job.status.terminal:
                queued = [s.id for s in self._successors_in(pipe, job) if s.status is Status.queued]
                return FinishResult(job=job, enqueue=queued, applied=False, task=task)
            now = utcnow()
            job = job.model_copy(
                update={
                    "status": status,
                    "finished_at": now,
                    "summary": summary if summary is not None else job.summary,
                    "error": error,
                }
            )
            created = [s for s, e in zip(successors, existing, strict=True) if e is None]
            enqueue = [s.id for s in created] + [e.id for e in existing if e is not None and e.status is Status.queued]
            task_terminal_event: str | None = None
            if task_update is not None and not task.status.terminal:
                changes: dict[str, Any] = {"updated_at": now}
                if task_update.status is not None:
                    changes["status"] = task_update.status
                    if task_update.status.terminal:
                        task_terminal_event = f"task.{task_update.status.value}"
                if task_update.result is not None:
                    changes["result"] = task_update.result
                if task_update.error is not None:
                    changes["error"] = task_update.error
                task = task.model_copy(update=changes)
            if task.status.terminal and task_terminal_event is None:
                enqueue = []  # the task ended meanwhile (e.g. cancelled): start nothing new
                created = []
            pipe.multi()
            pipe.set(job_key, job.model_dump_json())
            pipe.delete(self.lease_key(job_id))
            pipe.hdel(self.redriven_key, job_id)
            if output is not None:
                pipe.set(self.output_key(job.id), json.dumps(output, separators=(",", ":")), ex=self.event_ttl_s)
            data = self._job_event_data(job)
            if error is not None:
                data["error"] = error.model_dump(mode="json")
            self._xadd(pipe, task.id, f"job.{status.value}", job.id, data)
            for message in progress:
                self._xadd(pipe, task.id, "task.progress", job.id, {"message": message})
            for s in created:
                pipe.set(self.job_key(s.id), s.model_dump_json())
                pipe.rpush(self.jobs_key(task.id), s.id)
                self._xadd(pipe, task.id, "job.queued", s.id, self._job_event_data(s))
            if task_update is not None:
                pipe.set(task_key, task.model_dump_json())
            if task_terminal_event is not None:
                result = task.result.model_dump(mode="json") if task.result else None
                err = task.error.model_dump(mode="json") if task.error else None
                self._xadd(
                    pipe,
                    task.id,
                    task_terminal_event,
                    data={"result": result, "error": err, "message": task_update.message if task_update else ""},
                )
                pipe.expire(self.events_key(task.id), self.event_ttl_s)
            if task.status.terminal:
                pipe.srem(self.active_key, task.id)
            return FinishResult(job=job, enqueue=enqueue, applied=True, task=task)

        return self.r.transaction(txn, job_key, task_key, *succ_keys, value_from_callable=True)

    def _successors_in(self, client: Any, job: Job) -> list[Job]:
        ids = [_text(v) for v in client.lrange(self.jobs_key(job.task_id), 0, -1)]
        jobs = [self._get_model(client, self.job_key(i), Job) for i in ids]
        return [j for j in jobs if j is not None and j.parent_id == job.id]

    def cancel_task(self, task_id: str) -> Task:
        """Mark a task cancelled (its queued jobs are then skipped); idempotent for a cancelled task.

        Raises :class:`TaskNotFoundError`, or :class:`TaskFinishedError` when it already succeeded or failed.
        """
        task_key = self.task_key(task_id)

        def txn(pipe: Any) -> Task:
            task: Task | None = self._get_model(pipe, task_key, Task)
            if task is None:
                raise TaskNotFoundError(task_id)
            if task.status is Status.cancelled:
                return task
            if task.status.terminal:
                raise TaskFinishedError(task)
            task = task.model_copy(update={"status": Status.cancelled, "updated_at": utcnow()})
            pipe.multi()
            pipe.set(task_key, task.model_dump_json())
            self._xadd(pipe, task_id, "task.cancelled", data={"message": "cancelled on request"})
            pipe.expire(self.events_key(task_id), self.event_ttl_s)
            pipe.srem(self.active_key, task_id)
            return task

        return self.r.transaction(txn, task_key, value_from_callable=True)

    def fail_task(self, task_id: str, error: ErrorInfo, result: TaskResult | None = None) -> Task:
        """End a non-terminal task ``failed`` with ``error`` (used when no job can carry the failure)."""
        task_key = self.task_key(task_id)

        def txn(pipe: Any) -> Task:
            task: Task | None = self._get_model(pipe, task_key, Task)
            if task is None:
                raise TaskNotFoundError(task_id)
            if task.status.terminal:
                return task
            task = task.model_copy(
                update={"status": Status.failed, "error": error, "result": result, "updated_at": utcnow()}
            )
            pipe.multi()
            pipe.set(task_key, task.model_dump_json())
            self._xadd(
                pipe,
                task_id,
                "task.failed",
                data={
                    "result": result.model_dump(mode="json") if result else None,
                    "error": error.model_dump(mode="json"),
                },
            )
            pipe.expire(self.events_key(task_id), self.event_ttl_s)
            pipe.srem(self.active_key, task_id)
            return task

        return self.r.transaction(txn, task_key, value_from_callable=True)
