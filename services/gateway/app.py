"""The gateway's HTTP API: tasks, their jobs and events, benchmarks, health.

Routes are thin: they parse the contracts, call the :class:`~services.gateway.store.Store` and the
queue, and map domain errors to ``Problem`` answers. The episode loop itself runs in jobs
(:mod:`services.gateway.jobs`), inline (embedded mode) or in Celery workers (distributed mode).

An unknown benchmark name in ``POST /v1/tasks`` is answered ``404`` (the named benchmark is a
resource that does not exist; the body itself is schema-valid, so a 422 would claim it is
malformed), with the known names in the message.
"""

from __future__ import annotations

import asyncio
import json
import logging
import time
import uuid
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import dataclass
from typing import Annotated, Any

import redis as redis_lib
from fastapi import Depends, FastAPI, Header, HTTPException, Path, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, StreamingResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from redis import asyncio as redis_asyncio

from adaptpnp.contracts import (
    BenchmarkInfo,
    BenchmarkList,
    BenchmarkScene,
    ErrorCode,
    ErrorInfo,
    Event,
    Health,
    JobList,
    Problem,
    SceneSpec,
    Status,
    Task,
    TaskAccepted,
    TaskCreate,
)
from adaptpnp.errors import http_status
from services.common.auth import check_exposure
from services.common.clients import Clients, ServiceCallError
from services.common.http import ServiceError, _json_safe_errors, _problem, create_service_app
from services.gateway.auth import Keyring, LimitExceededError, TaskQuota
from services.gateway.dashboard.routes import dashboard_router
from services.gateway.jobs.chain import first_job
from services.gateway.jobs.runner import JobRunner
from services.gateway.queue import JobQueue
from services.gateway.reaper import Reaper
from services.gateway.settings import GatewaySettings
from services.gateway.store import (
    TERMINAL_TASK_EVENTS,
    AsyncEventReader,
    IdempotencyConflictError,
    Store,
    TaskFinishedError,
    TaskNotFoundError,
    body_hash,
    utcnow,
)

log = logging.getLogger("adaptpnp.gateway.app")

TASK_ID_PATTERN = r"^[A-Za-z0-9_.:-]{1,128}$"
EVENT_ID_PATTERN = r"^[0-9]{1,20}(-[0-9]{1,20})?$"
IDEMPOTENCY_KEY_PATTERN = r"^[\x21-\x7e]{1,255}$"

DESCRIPTION = """Public REST API of AdaptPNP: submit a manipulation task (an instruction plus a benchmark
name and seed, or a full scene spec), follow its episode loop as jobs and server-sent events, read the
outcome. Errors are `Problem` bodies with a closed-set `code`."""

TaskId = Annotated[str, Path(pattern=TASK_ID_PATTERN, description="Task id, as answered by POST /v1/tasks.")]


def _problem_response(description: str) -> dict[str, Any]:
    return {"model": Problem, "description": description}


_api_key = HTTPBearer(
    auto_error=False,
    scheme_name="ApiKey",
    description="An API key of GATEWAY_API_KEYS (or GATEWAY_API_KEYS_FILE), required when keys are configured.",
)


@dataclass(frozen=True)
class Caller:
    """Who is calling: the id of their API key (``None`` when the gateway runs without keys)."""

    owner: str | None


def current_caller(
    request: Request, credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_api_key)]
) -> Caller:
    """Route dependency: the caller's key id; 401 with ``WWW-Authenticate`` when keys are on and none is valid."""
    keyring: Keyring = request.app.state.keyring
    if not keyring.enabled:
        return Caller(owner=None)
    owner = keyring.identify(credentials.credentials if credentials is not None else None)
    if owner is None:
        challenge = 'Bearer realm="adaptpnp"' + (', error="invalid_token"' if credentials is not None else "")
        raise HTTPException(
            401,
            "missing or unknown API key: send Authorization: Bearer <key> with a key of GATEWAY_API_KEYS",
            headers={"WWW-Authenticate": challenge},
        )
    return Caller(owner=owner)


CurrentCaller = Annotated[Caller, Depends(current_caller)]

RATE_LIMITED = {
    "model": Problem,
    "description": "The API key is over its rate limit (GATEWAY_RATE_LIMIT_PER_MIN) or has as many unfinished tasks "
    "as it may (GATEWAY_MAX_ACTIVE_TASKS); header Retry-After says how many seconds to wait.",
    "headers": {"Retry-After": {"description": "Seconds to wait before retrying.", "schema": {"type": "integer"}}},
}


def _resolve_benchmark(name: str, seed: int) -> SceneSpec:
    from adaptpnp import benchmarks

    try:
        bench = benchmarks.get(name)
    except KeyError as exc:
        message = exc.args[0] if exc.args else f"unknown benchmark {name!r}"
        raise ServiceError(404, ErrorCode.invalid_request, f"{message} (GET /v1/benchmarks lists them)") from exc
    try:
        return bench.make_scene(seed)
    except ValueError as exc:
        raise ServiceError(422, ErrorCode.invalid_request, f"benchmark {name!r} seed {seed}: {exc}") from exc


def _intended_scene_errors(body: Any, errors: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Keep the validation errors of the scene form the client meant (``spec`` or ``benchmark``).

    ``scene`` is a union, so pydantic reports why the body is neither form; a client who sent a
    ``spec`` wants to hear what is wrong with it, not that ``benchmark`` is missing.
    """
    scene = body.get("scene") if isinstance(body, dict) else None
    if not isinstance(scene, dict):
        return errors
    drop = "BenchmarkScene" if "spec" in scene else "CustomScene" if "benchmark" in scene else None
    kept = []
    for err in errors:
        loc = err.get("loc", [])
        if drop is not None and drop in loc:
            continue
        kept.append(err | {"loc": [p for p in loc if p not in ("BenchmarkScene", "CustomScene")]})
    return kept or errors


def _sse(event: Event) -> str:
    data = json.dumps(event.model_dump(mode="json"), separators=(",", ":"))
    return f"id: {event.id}\nevent: {event.type}\ndata: {data}\n\n"


class _ThreadedEvents:
    """:class:`AsyncEventReader`'s reads over a sync store, in the thread pool (embedded mode, tests)."""

    def __init__(self, store: Store) -> None:
        self.store = store

    async def get_task(self, task_id: str) -> Task | None:
        return await run_in_threadpool(self.store.get_task, task_id)

    async def read_events(self, task_id: str, after: str = "0-0", *, block_ms: int | None = None) -> list[Event]:
        return await run_in_threadpool(self.store.read_events, task_id, after, block_ms=block_ms)


def _distributed_reaper(s: GatewaySettings, store: Store, q: JobQueue) -> Reaper:
    """The reaper of distributed mode: the broker's view from kombu's keys, its own executor client."""
    from services.gateway.worker import broker_pending

    executor = Clients.from_urls(s.planner_url, s.twin_url, s.executor_url).executor if s.cleanup_episodes else None
    return Reaper(
        store,
        q,
        interval_s=s.reaper_interval_s,
        grace_s=s.reaper_grace_s,
        max_runs=s.max_job_runs,
        pending=broker_pending(store.r, s.key_prefix),
        executor=executor,
    )


def create_app(
    settings: GatewaySettings | None = None,
    *,
    redis: redis_lib.Redis | None = None,
    queue: JobQueue | None = None,
    clients: Clients | None = None,
    async_redis: Any | None = None,
) -> FastAPI:
    """The gateway app.

    Defaults (distributed mode): a Redis client from ``settings.redis_url``, the Celery adapter
    :class:`~services.gateway.worker.CeleryQueue` and HTTP clients of the three services from the
    settings' URLs. Embedded mode and tests inject ``redis`` (e.g. ``fakeredis.FakeRedis()``), ``queue``
    (an :class:`~services.gateway.queue.InlineQueue`, which is bound to this app's runner if it has no
    handler yet) and ``clients``. The store, queue, runner and clients are on ``app.state`` (``store``,
    ``queue``, ``runner``, ``clients``, ``settings``).
    """
    s = settings or GatewaySettings()
    keyring = Keyring.from_settings(s)
    check_exposure("gateway", s.host, protected=keyring.enabled, variable="GATEWAY_API_KEYS or GATEWAY_API_KEYS_FILE")
    own_clients = clients is None
    r = redis if redis is not None else redis_lib.Redis.from_url(s.redis_url)
    store = Store(r, s.key_prefix, event_ttl_s=s.event_ttl_s, idempotency_ttl_s=s.idempotency_ttl_s)
    q: JobQueue
    if queue is not None:
        q = queue
    else:  # distributed mode: the Celery adapter, imported only when it is used
        from services.gateway.worker import CeleryQueue

        q = CeleryQueue()
    reaper = None if queue is not None else _distributed_reaper(s, store, q)
    # Event streams read over redis.asyncio (no thread held while a read blocks); an injected sync client
    # without an async twin (embedded mode, tests) falls back to thread-pool reads.
    if async_redis is None and redis is None:
        async_redis = redis_asyncio.Redis.from_url(s.redis_url)
    events_reader: Any = (
        AsyncEventReader(async_redis, s.key_prefix) if async_redis is not None else _ThreadedEvents(store)
    )
    cl = clients if clients is not None else Clients.from_urls(s.planner_url, s.twin_url, s.executor_url)
    runner = JobRunner(
        store, q, cl, s.artifact_dir, cleanup_episodes=s.cleanup_episodes, planning_budget_s=s.planning_budget_s
    )
    bind = getattr(q, "bind", None)
    if bind is not None and not getattr(q, "bound", True):
        bind(runner.run)

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        if reaper is not None:
            reaper.start()  # a pass at start-up, then every GATEWAY_REAPER_INTERVAL_S
        yield
        if reaper is not None:
            reaper.stop()
        if isinstance(events_reader, AsyncEventReader):
            await events_reader.close()
        if own_clients:
            cl.close()

    app = create_service_app(
        title="AdaptPNP gateway",
        description=DESCRIPTION,
        max_body_bytes=s.max_body_bytes,
        lifespan=lifespan,
        internal_token=None,  # the public API: API keys (current_caller), not the internal token
    )
    quota = TaskQuota(
        r, s.key_prefix, rate_per_min=s.rate_limit_per_min, max_active=s.max_active_tasks, active_ttl_s=s.event_ttl_s
    )

    def owned_task(task_id: str, caller: Caller) -> Task:
        """The task if this caller created it; otherwise 404 as for a missing one (its existence stays hidden)."""
        task = store.get_task(task_id)
        if task is None or task.owner != caller.owner:
            raise ServiceError(404, ErrorCode.invalid_request, str(TaskNotFoundError(task_id)))
        return task

    def is_active(task_id: str) -> bool:
        task = store.get_task(task_id)
        return task is not None and not task.status.terminal

    @app.exception_handler(RequestValidationError)
    async def _validation_error(_: Request, exc: RequestValidationError) -> JSONResponse:
        errors = _intended_scene_errors(exc.body, _json_safe_errors(exc.errors()))
        first = errors[0] if errors else {"loc": [], "msg": "invalid request"}
        where = ".".join(p for p in first["loc"] if p != "body") or "body"
        return _problem(422, f"invalid request at {where}: {first['msg']}", ErrorCode.invalid_request, errors)

    app.state.settings = s
    app.state.store = store
    app.state.queue = q
    app.state.clients = cl
    app.state.runner = runner
    app.state.reaper = reaper

    @app.exception_handler(redis_lib.ConnectionError)
    @app.exception_handler(redis_lib.TimeoutError)
    async def _redis_down(_: Request, exc: redis_lib.RedisError) -> JSONResponse:
        log.warning("Redis unavailable: %s", exc)  # the address goes to the log, never to the client
        response = _problem(
            503,
            "the gateway's record store (Redis) is unavailable; nothing was changed, retry in a few seconds",
            ErrorCode.service_unavailable,
        )
        response.headers["Retry-After"] = "5"
        return response

    # the dashboard: GET / and its read-only views (services/gateway/dashboard), behind the same API keys
    app.include_router(dashboard_router(store, s.artifact_dir, caller=current_caller))
    app.state.keyring = keyring
    app.state.quota = quota

    @app.post(
        "/v1/tasks",
        status_code=202,
        response_model=TaskAccepted,
        responses={
            409: _problem_response("The Idempotency-Key was used before with a different body."),
            429: RATE_LIMITED,
        },
        summary="Submit a task",
    )
    def create_task(
        body: TaskCreate,
        response: Response,
        caller: CurrentCaller,
        idempotency_key: Annotated[
            str,  # noqa: RUF013  # optional header typed str so its schema is a plain string, not string|null
            Header(
                alias="Idempotency-Key",
                pattern=IDEMPOTENCY_KEY_PATTERN,
                description="Optional client key (1-255 printable ASCII characters): resending the same key with "
                "the same body answers the same task id (header Idempotent-Replayed: true) and creates nothing; "
                "the same key with a different body is answered 409.",
            ),
        ] = None,  # type: ignore[assignment]
    ) -> TaskAccepted:
        """Accept a task: resolve its scene, record it with its first plan job, and enqueue that job.

        The scene is `{"benchmark": name, "seed": n}` (an unknown name is answered 404 listing the known
        ones) or `{"spec": SceneSpec}`. Nothing is written when the request is rejected. With API keys
        configured, each key has a rate limit and a bound on its unfinished tasks (429 with Retry-After).
        """
        if caller.owner is not None:
            try:
                quota.check(caller.owner, is_active)
            except LimitExceededError as exc:
                raise HTTPException(429, exc.message, headers={"Retry-After": str(exc.retry_after_s)}) from exc
        if isinstance(body.scene, BenchmarkScene):
            scene = _resolve_benchmark(body.scene.benchmark, body.scene.seed)
            source, benchmark, scene_seed = "benchmark", body.scene.benchmark, body.scene.seed
        else:
            scene, source, benchmark, scene_seed = body.scene.spec, "custom", None, 0
        now = utcnow()
        task = Task(
            id=str(uuid.uuid4()),
            instruction=body.instruction,
            scene_source=source,
            benchmark=benchmark,
            seed=body.options.seed if body.options.seed is not None else scene_seed,
            options=body.options,
            status=Status.queued,
            created_at=now,
            updated_at=now,
            owner=caller.owner,
        )
        job = first_job(task.id)
        try:
            task_id, created = store.create_task(
                task,
                scene,
                job,
                # each key has its own Idempotency-Key space: another key's equal key must not replay this task
                idempotency_key=idempotency_key
                if idempotency_key is None or caller.owner is None
                else f"{caller.owner}:{idempotency_key}",
                request_hash=body_hash(body.model_dump(mode="json")),
            )
        except IdempotencyConflictError as exc:
            raise ServiceError(409, ErrorCode.invalid_request, str(exc)) from exc
        response.headers["Location"] = f"/v1/tasks/{task_id}"
        if not created:
            response.headers["Idempotent-Replayed"] = "true"
            return TaskAccepted(task_id=task_id)
        if caller.owner is not None:
            quota.add_active(caller.owner, task_id)
        try:
            q.enqueue(job.id)
        except Exception as exc:
            log.exception("could not enqueue job %s", job.id)
            error = ErrorInfo(
                code=ErrorCode.service_unavailable,
                message=f"the job queue did not accept the task's first job ({type(exc).__name__}); "
                "check the Redis broker and retry with a new request",
            )
            store.fail_task(task_id, error)
            raise ServiceError(
                http_status(ErrorCode.service_unavailable), ErrorCode.service_unavailable, error.message
            ) from exc
        return TaskAccepted(task_id=task_id)

    @app.get("/v1/tasks/{task_id}", response_model=Task, summary="Read a task")
    def get_task(task_id: TaskId, caller: CurrentCaller) -> Task:
        """The task record: status, current attempt, result once finished."""
        return owned_task(task_id, caller)

    @app.get("/v1/tasks/{task_id}/jobs", response_model=JobList, summary="List a task's jobs")
    def list_jobs(task_id: TaskId, caller: CurrentCaller) -> JobList:
        """The task's jobs (plan, sample, select, execute, reflect) in creation order."""
        owned_task(task_id, caller)
        return JobList(jobs=store.list_jobs(task_id))

    @app.post(
        "/v1/tasks/{task_id}/cancel",
        response_model=Task,
        responses={409: _problem_response("The task already succeeded or failed.")},
        summary="Cancel a task",
    )
    def cancel_task(task_id: TaskId, caller: CurrentCaller) -> Task:
        """Cancel a queued or running task: its pending jobs are skipped. Cancelling twice is harmless."""
        owned_task(task_id, caller)
        try:
            return store.cancel_task(task_id)
        except TaskNotFoundError as exc:
            raise ServiceError(404, ErrorCode.invalid_request, str(exc)) from exc
        except TaskFinishedError as exc:
            raise ServiceError(409, ErrorCode.invalid_request, str(exc)) from exc

    @app.get(
        "/v1/tasks/{task_id}/events",
        response_class=StreamingResponse,
        responses={
            200: {
                "description": "Server-sent events: `id:` (a stream id), `event:` (the type) and `data:` (an Event "
                "as JSON) per event, and a `: heartbeat` comment when idle. The stream ends after the task's "
                "terminal event (task.succeeded, task.failed, task.cancelled).",
                "content": {"text/event-stream": {"schema": {"type": "string"}}},
            },
        },
        summary="Follow a task's events",
    )
    async def task_events(
        task_id: TaskId,
        request: Request,
        caller: CurrentCaller,
        last_event_id: Annotated[
            str,  # noqa: RUF013  # optional header typed str so its schema is a plain string, not string|null
            Header(
                alias="Last-Event-ID",
                pattern=EVENT_ID_PATTERN,
                description="Resume after this event id (like 1700000000000-0); without it the stream replays "
                "from the first event.",
            ),
        ] = None,  # type: ignore[assignment]
    ) -> StreamingResponse:
        """Replay the task's events (all, or after `Last-Event-ID`), then follow live until it ends."""
        await run_in_threadpool(owned_task, task_id, caller)
        start = last_event_id or "0-0"
        heartbeat_s = s.sse_heartbeat_s
        block_ms = max(50, int(min(1.0, heartbeat_s) * 1000))

        async def stream() -> AsyncIterator[str]:
            last = start
            last_sent = time.monotonic()
            while True:
                if await request.is_disconnected():
                    return
                events = await events_reader.read_events(task_id, last, block_ms=block_ms)
                for event in events:
                    yield _sse(event)
                    last = event.id
                    last_sent = time.monotonic()
                    if event.type in TERMINAL_TASK_EVENTS:
                        return
                if events:
                    continue
                task = await events_reader.get_task(task_id)
                if task is None or task.status.terminal:
                    # It ended between our reads (or its terminal event is before Last-Event-ID): flush and stop.
                    for event in await events_reader.read_events(task_id, last):
                        yield _sse(event)
                    return
                if time.monotonic() - last_sent >= heartbeat_s:
                    yield ": heartbeat\n\n"
                    last_sent = time.monotonic()

        return StreamingResponse(
            stream(),
            media_type="text/event-stream",
            headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
        )

    @app.get("/v1/benchmarks", response_model=BenchmarkList, summary="List benchmark tasks")
    def list_benchmarks(_caller: CurrentCaller) -> BenchmarkList:
        """The benchmark tasks a scene can name, with a default instruction for each."""
        from adaptpnp.benchmarks import REGISTRY

        return BenchmarkList(
            benchmarks=[
                BenchmarkInfo(name=b.name, kind=b.kind, description=b.description, instruction=b.instruction)
                for b in REGISTRY.values()
            ]
        )

    @app.get("/healthz", response_model=Health, summary="Liveness")
    def healthz() -> Health:
        """The process is alive (checks nothing else)."""
        return Health(status="ok")

    @app.get(
        "/readyz",
        response_model=Health,
        responses={503: {"model": Health, "description": "Redis or a downstream service is down."}},
        summary="Readiness",
    )
    async def readyz() -> JSONResponse:
        """Pings Redis and the planner, twin and executor `/healthz`; 503 when any of them is down."""
        started = time.monotonic()

        def ping_redis() -> str:
            try:
                r.ping()
                return "ok"
            except redis_lib.RedisError as exc:  # named, never addressed: /readyz is open to anyone
                return f"unavailable: Redis did not answer ({type(exc).__name__})"

        def ping(client: Any) -> str:
            try:
                health = client.healthz()
            except ServiceCallError as exc:
                return f"unavailable: {exc.error.message}"
            return "ok" if health.status == "ok" else f"unavailable: {health.checks}"

        names = ["redis", "planner", "twin", "executor"]
        results = await asyncio.gather(
            run_in_threadpool(ping_redis),
            run_in_threadpool(ping, cl.planner),
            run_in_threadpool(ping, cl.twin),
            run_in_threadpool(ping, cl.executor),
        )
        checks = dict(zip(names, results, strict=True))
        ok = all(v == "ok" for v in checks.values())
        health = Health(status="ok" if ok else "unavailable", checks=checks, elapsed_s=time.monotonic() - started)
        return JSONResponse(status_code=200 if ok else 503, content=health.model_dump(mode="json"))

    return app
