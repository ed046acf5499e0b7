"""Celery adapter of the twin: chunk tasks over Redis, and the runner that fans a request out to them.

Start workers with::

    celery -A services.twin.worker worker -Q twin --pool prefork -c 2

Queue reliability:

- JSON only: tasks, results and accepted content; the request travels as its contract's JSON.
- The chunk task is idempotent (same request and ids, same outcomes, nothing written but a
  running-task record), so it is acknowledged late (``acks_late``) and a worker process that dies
  mid-task has its message requeued (``reject_on_worker_lost``): another process evaluates the
  chunk again, and the job still sees each sample id exactly once.
- One message prefetched per process; the hard time limit (and the soft one below it) stays
  below the Redis visibility timeout, so a live task is never redelivered behind its back.
- Worker processes are recycled after ``max_tasks_per_child`` tasks (pybullet leaks in long runs).
- While a chunk runs, ``{key_prefix}:twin:running:{task_id}`` holds ``{"pid": ..., ...}`` with a TTL
  (operational visibility of which process runs what); it is deleted when the chunk ends.
"""

from __future__ import annotations

import json
import logging
import os
import time
from typing import Any
from urllib.parse import urlsplit, urlunsplit

import redis
from celery import Celery, Task, group, signals
from celery.exceptions import TimeoutError as CeleryTimeoutError
from kombu.exceptions import OperationalError

from adaptpnp.contracts.common import ErrorCode
from adaptpnp.contracts.rollouts import RolloutRequest
from adaptpnp.contracts.twin import SampleRequest
from services.common.logging import configure_logging, install_celery_context
from services.common.queueing import reliable_celery_conf
from services.twin.pipeline import evaluate_chunk
from services.twin.rollouts import RolloutChunk, RolloutWorldCache, simulate_chunk
from services.twin.settings import TwinSettings
from services.twin.types import ChunkResult, TwinError
from services.twin.world_cache import WorldCache

log = logging.getLogger("adaptpnp.twin.worker")

# Task ids travel in the Celery message headers; a worker process logs in the project's format.
install_celery_context(signals)
signals.setup_logging.connect(lambda **_: configure_logging("twin-worker"), weak=False, dispatch_uid="adaptpnp_logging")

#: Name of the chunk task: ``twin.evaluate_chunk(request_json: dict, sample_ids: list[int]) -> dict``.
TASK_NAME = "twin.evaluate_chunk"
#: Name of the rollout task: ``twin.rollout_chunk(request_json: dict, sequence_ids: list[int]) -> dict``.
ROLLOUT_TASK_NAME = "twin.rollout_chunk"

#: Seconds between checks for finished chunks while gathering (each poll's wait adds to a job's latency).
POLL_INTERVAL_S = 0.01


def running_key(key_prefix: str, task_id: str) -> str:
    """Redis key of the running-task record of a chunk task."""
    return f"{key_prefix}:twin:running:{task_id}"


def running_pattern(key_prefix: str) -> str:
    """Redis ``SCAN`` pattern of every running-task record."""
    return f"{key_prefix}:twin:running:*"


def redact_url(url: str) -> str:
    """A Redis URL without its password, fit for messages and logs."""
    parts = urlsplit(url)
    if parts.password is None:
        return url
    host = parts.hostname or ""
    netloc = f"{parts.username or ''}:***@{host}" + (f":{parts.port}" if parts.port else "")
    return urlunsplit((parts.scheme, netloc, parts.path, parts.query, parts.fragment))


def create_celery_app(settings: TwinSettings | None = None) -> Celery:
    """A Celery app configured from ``settings``, with the chunk task registered."""
    settings = settings or TwinSettings()
    app = Celery("adaptpnp_twin", broker=settings.redis_url, backend=settings.redis_url)
    app.conf.update(
        **reliable_celery_conf(
            key_prefix=settings.key_prefix,
            queue=settings.queue,
            task_name=TASK_NAME,
            time_limit_s=settings.task_time_limit_s,
            soft_time_limit_s=settings.soft_time_limit_s,
            visibility_timeout_s=settings.visibility_timeout_s,
            max_tasks_per_child=settings.max_tasks_per_child,
            result_expires_s=settings.result_expires_s,
        ),
        task_acks_on_failure_or_timeout=True,
        worker_max_memory_per_child=settings.max_memory_per_child_kb or None,
        broker_connection_timeout=4,
        task_publish_retry_policy={"max_retries": 3, "interval_start": 0, "interval_step": 0.5, "interval_max": 1},
    )
    app.twin_settings = settings  # type: ignore[attr-defined]
    clients: dict[int, redis.Redis] = {}
    worlds = WorldCache(settings.world_cache_size)  # per process: a forked child starts it afresh

    def _redis() -> redis.Redis:
        pid = os.getpid()  # one client per process: connections must not cross a fork
        if pid not in clients:
            clients.clear()
            clients[pid] = redis.Redis.from_url(settings.redis_url, socket_timeout=2.0, socket_connect_timeout=2.0)
        return clients[pid]

    @app.task(name=TASK_NAME, bind=True, shared=False, acks_late=True, reject_on_worker_lost=True)
    def evaluate_chunk_task(self: Task, request_json: dict[str, Any], sample_ids: list[int]) -> dict[str, Any]:
        """Evaluate one chunk of sample ids of a request; the ChunkResult as JSON."""
        request = SampleRequest.model_validate(request_json)
        task_id = self.request.id or ""
        key = running_key(settings.key_prefix, task_id)
        record = {
            "pid": os.getpid(),
            "hostname": self.request.hostname,
            "task_id": task_id,
            "object": request.step.object,
            "first_sample_id": sample_ids[0] if sample_ids else None,
            "n": len(sample_ids),
            "started_at": time.time(),
            "redelivered": bool((self.request.delivery_info or {}).get("redelivered")),
        }
        try:
            _redis().set(key, json.dumps(record), ex=settings.running_key_ttl_s)
        except redis.RedisError as exc:  # visibility only: never fail the chunk over it
            log.warning("could not write running record %s: %s", key, exc)
        try:
            result = evaluate_chunk(request, sample_ids, cache=worlds)
        finally:
            try:
                _redis().delete(key)
            except redis.RedisError as exc:
                log.warning("could not delete running record %s (it expires by itself): %s", key, exc)
        result.task_id = task_id
        result.hostname = self.request.hostname
        return result.model_dump(mode="json")

    rollout_worlds = RolloutWorldCache()  # the MPPI baseline's worlds, apart from the sampler's

    @app.task(name=ROLLOUT_TASK_NAME, shared=False, acks_late=True, reject_on_worker_lost=True)
    def rollout_chunk_task(request_json: dict[str, Any], sequence_ids: list[int]) -> dict[str, Any]:
        """Roll out one chunk of poke sequences of a request; the RolloutChunk as JSON."""
        request = RolloutRequest.model_validate(request_json)
        return simulate_chunk(request, sequence_ids, cache=rollout_worlds).model_dump(mode="json")

    return app


class CeleryRunner:
    """Fans the chunks of a request out as a group of chunk tasks and gathers them, in order.

    Raises :class:`TwinError`: ``timeout`` when the chunks do not all finish within
    ``gather_timeout_s`` (no worker running, or too few), ``service_unavailable`` when Redis cannot
    be reached, ``internal_error`` when a chunk task failed.
    """

    def __init__(self, app: Celery, *, gather_timeout_s: float | None = None, queue: str | None = None) -> None:
        settings: TwinSettings = getattr(app, "twin_settings", None) or TwinSettings()
        self.app = app
        self.gather_timeout_s = gather_timeout_s if gather_timeout_s is not None else settings.gather_timeout_s
        self.queue = queue or settings.queue
        self.redis_url = settings.redis_url
        self.broker = redact_url(settings.redis_url)

    def _check_broker(self) -> None:
        """Fail fast, with ``service_unavailable``, when Redis does not answer (Celery would retry for long)."""
        try:
            client = redis.Redis.from_url(self.redis_url, socket_timeout=2.0, socket_connect_timeout=2.0)
            try:
                client.ping()
            finally:
                client.close()
        except (redis.RedisError, OSError) as exc:
            raise TwinError(
                ErrorCode.service_unavailable,
                f"cannot queue twin chunk tasks: Redis at {self.broker} does not answer ({exc}); start Redis or fix "
                "TWIN_REDIS_URL",
            ) from exc

    @classmethod
    def from_settings(cls, settings: TwinSettings) -> CeleryRunner:
        """A runner on a fresh Celery app built from ``settings``."""
        return cls(create_celery_app(settings), gather_timeout_s=settings.gather_timeout_s, queue=settings.queue)

    def run(self, request: SampleRequest, chunks: list[list[int]]) -> list[ChunkResult]:
        """Send one task per chunk, wait for all, return their results in chunk order."""
        raw = self._gather(TASK_NAME, request.model_dump(mode="json"), chunks, "twin chunk")
        return [ChunkResult.model_validate(r) for r in raw]

    def run_rollouts(self, request: RolloutRequest, chunks: list[list[int]]) -> list[RolloutChunk]:
        """The same fan-out for poke rollouts: one ``twin.rollout_chunk`` task per chunk of sequence ids."""
        raw = self._gather(ROLLOUT_TASK_NAME, request.model_dump(mode="json"), chunks, "twin rollout")
        return [RolloutChunk.model_validate(r) for r in raw]

    def _gather(self, task_name: str, payload: dict[str, Any], chunks: list[list[int]], what: str) -> list[Any]:
        """Send a group of ``task_name`` tasks (one per chunk) and wait for all; their raw results in order."""
        self._check_broker()
        sigs = [self.app.signature(task_name, args=(payload, ids), queue=self.queue) for ids in chunks]
        try:
            pending = group(sigs).apply_async()
        except (OperationalError, redis.RedisError, OSError, RuntimeError) as exc:
            raise TwinError(
                ErrorCode.service_unavailable, f"cannot queue {what} tasks on {self.broker}: {exc}"
            ) from exc
        try:
            raw = pending.get(timeout=self.gather_timeout_s, propagate=True, interval=POLL_INTERVAL_S)
        except CeleryTimeoutError as exc:
            done = pending.completed_count()
            pending.revoke()
            raise TwinError(
                ErrorCode.timeout,
                f"only {done} of {len(chunks)} {what} tasks finished within {self.gather_timeout_s:.0f} s; "
                f"check that twin workers run (`celery -A services.twin.worker worker -Q {self.queue}`) "
                f"against {self.broker}, or raise TWIN_GATHER_TIMEOUT_S",
            ) from exc
        except (OperationalError, redis.RedisError, OSError) as exc:
            raise TwinError(
                ErrorCode.service_unavailable, f"lost the twin result backend {self.broker}: {exc}"
            ) from exc
        except Exception as exc:
            pending.revoke()
            raise TwinError(ErrorCode.internal_error, f"a {what} task failed: {type(exc).__name__}: {exc}") from exc
        try:
            pending.forget()
        except Exception as exc:  # results expire anyway
            log.debug("could not forget group results: %s", exc)
        return list(raw)


def ping_workers(app: Celery, timeout_s: float, queue: str | None = None) -> list[str]:
    """Names of the workers that answered within ``timeout_s`` and consume ``queue`` (default: the twin queue).

    Asks each worker for its active queues (a control broadcast, like ``ping``), so workers of other
    queues sharing the broker (the gateway's episode workers) do not count.
    """
    settings: TwinSettings = getattr(app, "twin_settings", None) or TwinSettings()
    wanted = queue or settings.queue
    replies = app.control.inspect(timeout=timeout_s).active_queues() or {}
    return sorted(name for name, queues in replies.items() if any(q.get("name") == wanted for q in queues or []))


#: The app ``celery -A services.twin.worker`` runs (settings from the environment).
app = create_celery_app()
