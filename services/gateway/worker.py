"""Celery worker of the gateway's episode jobs: ``celery -A services.gateway.worker worker -Q episodes``.

The Celery adapters of the episode jobs. :class:`CeleryQueue` is the
:class:`~services.gateway.queue.JobQueue` of distributed mode (the gateway app and the runner enqueue
to it). The task ``run_job(job_id)`` hands the id to :class:`~services.gateway.jobs.runner.JobRunner`,
built once per worker process from :class:`~services.gateway.settings.GatewaySettings` (after the
fork, so no Redis or HTTP connection is shared between processes).

Reliability: JSON only; ``acks_late`` with ``reject_on_worker_lost`` so a job whose worker dies is
redelivered (the runner makes that safe: terminal jobs are not rerun, successors are created
once, executor steps are deduplicated by step id); one message prefetched per process; hard
and soft time limits below the Redis visibility timeout, so a live job is never redelivered
while it runs; worker processes recycled after ``worker_max_tasks_per_child`` jobs. The visibility
timeout is only the last resort: a running job's lease (``GATEWAY_JOB_LEASE_S``, renewed by the
runner's heartbeat) lets the gateway's reaper re-drive the job of a dead worker within one lease
(:mod:`services.gateway.reaper`, which reads the broker's view through :func:`broker_pending`).
"""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import Callable
from typing import Any

from celery import Celery, signals

from services.common.logging import configure_logging, install_celery_context
from services.common.queueing import reliable_celery_conf
from services.gateway.jobs.runner import JobRunner
from services.gateway.settings import GatewaySettings

log = logging.getLogger("adaptpnp.gateway.worker")

# Task ids travel in the Celery message headers; a worker process logs in the project's format.
install_celery_context(signals)
signals.setup_logging.connect(
    lambda **_: configure_logging("gateway-worker"), weak=False, dispatch_uid="adaptpnp_logging"
)

#: Celery queue the gateway's episode jobs go to.
EPISODES_QUEUE = "episodes"


class CeleryQueue:
    """Sends job ids to the Celery ``episodes`` queue (:func:`run_job`).

    The Celery task id is the job id, so the queue message and the job record share one id.
    """

    def __init__(self, task: Any | None = None, *, queue: str = EPISODES_QUEUE) -> None:
        self._task = task
        self.queue = queue

    def _celery_task(self) -> Any:
        if self._task is None:
            self._task = run_job
        return self._task

    def enqueue(self, job_id: str) -> None:
        self._celery_task().apply_async(args=[job_id], task_id=job_id, queue=self.queue)


def broker_pending(client: Any, key_prefix: str, queue: str = EPISODES_QUEUE) -> Callable[[], dict[str, str]]:
    """A function mapping the job ids the broker holds to ``"queued"`` (in ``queue``) or ``"reserved"`` (unacked).

    Reads kombu's Redis keys (``<prefix>:celery:<queue>``, its priority sub-queues and ``<prefix>:celery:unacked``);
    the reaper uses it to tell a lost message from one that is still waiting.
    """
    base = f"{key_prefix}:celery:"

    def job_id(raw: Any) -> str | None:
        try:
            message = json.loads(raw)
            if isinstance(message, list):  # unacked: [message, exchange, routing_key]
                message = message[0]
            found = message.get("headers", {}).get("id")
        except (ValueError, AttributeError, IndexError, TypeError):
            return None
        return str(found) if found else None

    def pending() -> dict[str, str]:
        held: dict[str, str] = {}
        for raw in client.hvals(f"{base}unacked"):
            if (i := job_id(raw)) is not None:
                held[i] = "reserved"
        for key in client.scan_iter(match=f"{base}{queue}*", count=100):
            if client.type(key) in (b"list", "list"):
                for raw in client.lrange(key, 0, -1):
                    if (i := job_id(raw)) is not None:
                        held[i] = "queued"
        return held

    return pending


def make_celery(settings: GatewaySettings | None = None) -> Celery:
    """The Celery app of the episode jobs, configured from ``settings``."""
    s = settings or GatewaySettings()
    app = Celery("adaptpnp-gateway", broker=s.redis_url, backend=s.redis_url)
    hard = s.job_time_limit_s
    app.conf.update(
        **reliable_celery_conf(
            key_prefix=s.key_prefix,
            queue=EPISODES_QUEUE,
            task_name="services.gateway.worker.run_job",
            time_limit_s=hard,
            soft_time_limit_s=max(hard - 30, 1),
            visibility_timeout_s=hard + 600,
            max_tasks_per_child=s.worker_max_tasks_per_child,
            result_expires_s=3600,
        ),
        task_ignore_result=True,
    )
    return app


app = make_celery()

_runner: JobRunner | None = None
_runner_lock = threading.Lock()


def get_runner() -> JobRunner:
    """The process's runner, built on first use (after the worker process forked)."""
    global _runner
    with _runner_lock:
        if _runner is None:
            import redis

            from services.common.clients import Clients
            from services.gateway.store import Store

            s = GatewaySettings()
            store = Store(
                redis.Redis.from_url(s.redis_url),
                s.key_prefix,
                event_ttl_s=s.event_ttl_s,
                idempotency_ttl_s=s.idempotency_ttl_s,
            )
            from services.gateway.jobs.recovery import DeferPolicy

            clients = Clients.from_urls(s.planner_url, s.twin_url, s.executor_url)
            for client in (clients.planner, clients.twin, clients.executor):
                client.retries, client.backoff_s = s.call_retries, s.call_backoff_s
            _runner = JobRunner(
                store,
                CeleryQueue(),
                clients,
                s.artifact_dir,
                cleanup_episodes=s.cleanup_episodes,
                planning_budget_s=s.planning_budget_s,
                lease_s=s.job_lease_s,
                defer=DeferPolicy(max_wait_s=s.defer_max_s),
                defer_via_store=True,
            )
        return _runner


@app.task(name="services.gateway.worker.run_job", acks_late=True, reject_on_worker_lost=True)
def run_job(job_id: str) -> str | None:
    """Run one episode job by id; returns the job's status afterwards."""
    job = get_runner().run(job_id)
    return None if job is None else job.status.value
