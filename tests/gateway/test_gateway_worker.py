"""The Celery adapters of the episode jobs: the worker's configuration and the Celery queue."""

from __future__ import annotations

import pytest

from services.gateway.queue import InlineQueue, JobQueue
from services.gateway.settings import GatewaySettings
from services.gateway.worker import CeleryQueue, make_celery, run_job


def test_celery_is_json_only_acks_late_and_times_out_before_redelivery() -> None:
    conf = make_celery(GatewaySettings(job_time_limit_s=600, worker_max_tasks_per_child=7)).conf
    assert conf.task_serializer == "json" and conf.result_serializer == "json"
    assert conf.accept_content == ["json"]
    assert conf.task_acks_late is True and conf.task_reject_on_worker_lost is True
    assert conf.worker_prefetch_multiplier == 1
    assert conf.task_soft_time_limit < conf.task_time_limit < conf.broker_transport_options["visibility_timeout"]
    assert conf.worker_max_tasks_per_child == 7


def test_redis_url_comes_from_either_variable(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("REDIS_URL", "redis://example:6379/3")
    assert GatewaySettings().redis_url == "redis://example:6379/3"
    monkeypatch.setenv("GATEWAY_REDIS_URL", "redis://other:6379/4")
    assert GatewaySettings().redis_url == "redis://other:6379/4"
    assert make_celery(GatewaySettings()).conf.broker_url == "redis://other:6379/4"


def test_celery_queue_sends_the_job_id_as_task_id_to_the_episodes_queue() -> None:
    sent = []

    class Recorder:
        def apply_async(self, **kwargs):
            sent.append(kwargs)

    CeleryQueue(Recorder()).enqueue("job-1")
    assert sent == [{"args": ["job-1"], "task_id": "job-1", "queue": "episodes"}]
    assert run_job.name == "services.gateway.worker.run_job"
    assert isinstance(CeleryQueue(), JobQueue) and isinstance(InlineQueue(), JobQueue)
