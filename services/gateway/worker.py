"""Celery worker of the gateway's episode jobs: ``celery -A services.gateway.worker worker -Q episodes``.

A thin adapter: the task ``run_job(job_id)`` hands the id to :class:`~services.gateway.loop.JobRunner`,
built once per worker process from :class:`~services.gateway.settings.GatewaySettings` (after the
fork, so no Redis or HTTP connection is shared between processes).

Reliability: JSON only; ``acks_late`` with ``reject_on_worker_lost`` so a job whose worker dies is
redelivered (the runner makes that safe: terminal jobs are not rerun, successors are created
once, executor steps are deduplicated by step id); one message prefetched per process; hard
and soft time limits below the Redis visibility timeout, so a live job is never redelivered
while it runs; worker processes recycled after ``worker_max_tasks_per_child`` jobs.
"""

from __future__ import annotations

import logging
import threading

from celery import Celery

from services.gateway.loop import JobRunner
from services.gateway.queue import EPISODES_QUEUE, CeleryQueue
from services.gateway.settings import GatewaySettings

log = logging.getLogger("adaptpnp.gateway.worker")


def make_celery(settings: GatewaySettings | None = None) -> Celery:
    """The Celery app of the episode jobs, configured from ``settings``."""
    s = settings or GatewaySettings()
    app = Celery("adaptpnp-gateway", broker=s.redis_url, backend=s.redis_url)
    hard = s.job_time_limit_s
    app.conf.update(
        task_serializer="json",
        result_serializer="json",
        accept_content=["json"],
        result_accept_content=["json"],
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        worker_prefetch_multiplier=1,
        task_time_limit=hard,
        task_soft_time_limit=max(hard - 30, 1),
        broker_transport_options={"visibility_timeout": hard + 600, "global_keyprefix": f"{s.key_prefix}:celery:"},
        result_backend_transport_options={"global_keyprefix": f"{s.key_prefix}:celery:"},
        result_expires=3600,
        task_ignore_result=True,
        worker_max_tasks_per_child=s.worker_max_tasks_per_child,
        task_default_queue=EPISODES_QUEUE,
        task_routes={"services.gateway.worker.run_job": {"queue": EPISODES_QUEUE}},
        broker_connection_retry_on_startup=True,
        worker_hijack_root_logger=False,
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

            from adaptpnp.clients import Clients
            from services.gateway.store import Store

            s = GatewaySettings()
            store = Store(
                redis.Redis.from_url(s.redis_url),
                s.key_prefix,
                event_ttl_s=s.event_ttl_s,
                idempotency_ttl_s=s.idempotency_ttl_s,
            )
            clients = Clients.from_urls(s.planner_url, s.twin_url, s.executor_url)
            _runner = JobRunner(store, CeleryQueue(), clients, s.artifact_dir, cleanup_episodes=s.cleanup_episodes)
        return _runner


@app.task(name="services.gateway.worker.run_job", acks_late=True, reject_on_worker_lost=True)
def run_job(job_id: str) -> str | None:
    """Run one episode job by id; returns the job's status afterwards."""
    job = get_runner().run(job_id)
    return None if job is None else job.status.value
