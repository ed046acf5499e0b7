"""Prometheus metrics of every process, with ``prometheus_client`` (the reference instrumentation library).

Every service app serves ``GET /metrics`` (``create_service_app`` adds it with :func:`metrics_response`)
and counts its requests per route template (:class:`RequestMetrics`: the route's path pattern, never the
raw path, so ids do not explode the label set). The domain counters below are updated where the work
happens: the gateway's job runner (jobs, tasks, replans), the twin's sampler (candidates), the planner
(VLM calls, tokens, retries).

Processes: in one process (embedded mode) all four apps share the default registry and each app's
``/metrics`` shows everything. In the distributed stack Celery workers serve no HTTP: when
``PROMETHEUS_MULTIPROC_DIR`` is set (``adaptpnp up`` sets it for all its children) each process writes its
values there and ``/metrics`` aggregates every process of the machine (prometheus_client's multiprocess
mode), so job counters updated in a worker appear on the gateway's ``/metrics``.
"""

from __future__ import annotations

import os
import time
from typing import Any

from prometheus_client import (
    CONTENT_TYPE_LATEST,
    REGISTRY,
    CollectorRegistry,
    Counter,
    Histogram,
    generate_latest,
)

_LATENCY_BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120, 300)
_JOB_BUCKETS = (0.01, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120, 300, 600, 1800)

HTTP_REQUESTS = Counter(
    "adaptpnp_http_requests",
    "HTTP requests answered, by service, method, route template and status code.",
    ["service", "method", "route", "status"],
)
HTTP_LATENCY = Histogram(
    "adaptpnp_http_request_duration_seconds",
    "Time to answer an HTTP request (until the response starts), by service, method and route template.",
    ["service", "method", "route"],
    buckets=_LATENCY_BUCKETS,
)
TASKS_FINISHED = Counter(
    "adaptpnp_tasks_finished",
    "Tasks that reached a final state, by status and error code ('' when none).",
    ["status", "error_code"],
)
TASK_REPLANS = Histogram(
    "adaptpnp_task_replans",
    "Replans a finished task used.",
    buckets=(0, 1, 2, 3, 4, 5, 6, 8, 10),
)
JOBS_FINISHED = Counter(
    "adaptpnp_jobs_finished",
    "Episode jobs finished, by kind, status and error code ('' when none).",
    ["kind", "status", "error_code"],
)
JOB_DURATION = Histogram(
    "adaptpnp_job_duration_seconds", "Time a job ran in a worker, by kind.", ["kind"], buckets=_JOB_BUCKETS
)
JOB_QUEUE_WAIT = Histogram(
    "adaptpnp_job_queue_wait_seconds",
    "Time from a job's enqueueing to a worker starting it, by kind.",
    ["kind"],
    buckets=_JOB_BUCKETS,
)
TWIN_CANDIDATES = Counter(
    "adaptpnp_twin_candidates_evaluated",
    "Sub-goal candidates simulated and checked by the twin, by primitive; with "
    "adaptpnp_twin_sample_seconds_total this gives candidates per second.",
    ["primitive"],
)
TWIN_SAMPLE_SECONDS = Counter(
    "adaptpnp_twin_sample_seconds", "Wall time the twin spent sampling candidates, by primitive.", ["primitive"]
)
VLM_CALLS = Counter(
    "adaptpnp_vlm_calls",
    "Planner model calls (plan, reflect, select, ground), by backend, call and outcome (ok or error).",
    ["backend", "call", "outcome"],
)
VLM_TOKENS = Counter(
    "adaptpnp_vlm_tokens",
    "Tokens a hosted model reported using, by backend and kind (prompt, completion).",
    ["backend", "kind"],
)
VLM_RETRIES = Counter("adaptpnp_vlm_retries", "Retried model requests (after a 429, a 5xx or a timeout).", ["backend"])


def error_code_of(error: Any) -> str:
    """The ``code`` of an ``ErrorInfo`` (or None) as a label value."""
    code = getattr(error, "code", None)
    return str(getattr(code, "value", code)) if code is not None else ""


def registry() -> CollectorRegistry:
    """The registry ``/metrics`` serves: every process of the machine in multiprocess mode, else this one."""
    if os.environ.get("PROMETHEUS_MULTIPROC_DIR"):
        from prometheus_client import multiprocess

        reg = CollectorRegistry()
        multiprocess.MultiProcessCollector(reg)
        return reg
    return REGISTRY


def metrics_response() -> tuple[bytes, str]:
    """The body and content type of a ``/metrics`` answer."""
    return generate_latest(registry()), CONTENT_TYPE_LATEST


class RequestMetrics:
    """Pure ASGI middleware counting requests and timing them per route template (``/v1/tasks/{task_id}``).

    Requests that match no route are counted under the route ``unmatched``; ``/metrics`` itself is not counted.
    """

    def __init__(self, app: Any, service: str) -> None:
        self.app = app
        self.service = service

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope.get("path") == "/metrics":
            await self.app(scope, receive, send)
            return
        started = time.perf_counter()
        status = {"code": 500, "timed": False}

        def observe() -> None:
            if status["timed"]:
                return
            status["timed"] = True
            route = scope.get("route")
            template = getattr(route, "path", None) or "unmatched"
            HTTP_LATENCY.labels(self.service, scope["method"], template).observe(time.perf_counter() - started)
            HTTP_REQUESTS.labels(self.service, scope["method"], template, str(status["code"])).inc()

        async def counting_send(message: Any) -> None:
            if message["type"] == "http.response.start":
                status["code"] = message["status"]
                observe()
            await send(message)

        try:
            await self.app(scope, receive, counting_send)
        finally:
            observe()


def observe_job(job: Any) -> None:
    """Count a finished job (a ``Job`` record) and time it: run time and queue wait, by kind."""
    kind = str(getattr(job.kind, "value", job.kind))
    status = str(getattr(job.status, "value", job.status))
    JOBS_FINISHED.labels(kind, status, error_code_of(job.error)).inc()
    if job.started_at is not None:
        JOB_QUEUE_WAIT.labels(kind).observe(max(0.0, (job.started_at - job.created_at).total_seconds()))
        if job.finished_at is not None:
            JOB_DURATION.labels(kind).observe(max(0.0, (job.finished_at - job.started_at).total_seconds()))


def observe_task(task: Any) -> None:
    """Count a task that reached its final state (a ``Task`` record), with its replans."""
    status = str(getattr(task.status, "value", task.status))
    TASKS_FINISHED.labels(status, error_code_of(task.error)).inc()
    replans = task.result.replans if task.result is not None else task.attempt
    TASK_REPLANS.observe(replans)
