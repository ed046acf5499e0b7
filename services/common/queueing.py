"""Celery settings every queue of the project shares (plain data: no Celery import here).

Queue reliability from the start: JSON only, late acks with requeue when a worker process dies
(the tasks are idempotent), one message prefetched at a time, time limits below the Redis
visibility timeout (so a live task is never redelivered), worker processes recycled after a
number of tasks (pybullet leaks in long runs), and every key under the deployment's prefix.
"""

from __future__ import annotations

from typing import Any


def reliable_celery_conf(
    *,
    key_prefix: str,
    queue: str,
    task_name: str,
    time_limit_s: int,
    soft_time_limit_s: int,
    visibility_timeout_s: int,
    max_tasks_per_child: int,
    result_expires_s: int,
) -> dict[str, Any]:
    """``app.conf.update`` arguments for a queue whose single task ``task_name`` goes to ``queue``."""
    if not soft_time_limit_s < time_limit_s < visibility_timeout_s:
        raise ValueError(
            f"need soft limit ({soft_time_limit_s} s) < hard limit ({time_limit_s} s) < Redis visibility timeout "
            f"({visibility_timeout_s} s), or a running task would be redelivered while still alive"
        )
    prefix = f"{key_prefix}:celery:"
    return {
        "task_serializer": "json",
        "result_serializer": "json",
        "accept_content": ["json"],
        "result_accept_content": ["json"],
        "task_acks_late": True,
        "task_reject_on_worker_lost": True,
        "worker_prefetch_multiplier": 1,
        "task_time_limit": time_limit_s,
        "task_soft_time_limit": soft_time_limit_s,
        "broker_transport_options": {"visibility_timeout": visibility_timeout_s, "global_keyprefix": prefix},
        "result_backend_transport_options": {"global_keyprefix": prefix},
        "result_expires": result_expires_s,
        "worker_max_tasks_per_child": max_tasks_per_child,
        "task_default_queue": queue,
        "task_routes": {task_name: {"queue": queue}},
        "broker_connection_retry_on_startup": True,
        "worker_hijack_root_logger": False,
        "enable_utc": True,
    }
