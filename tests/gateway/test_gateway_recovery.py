"""Recovery paths of the gateway: leases and the reaper, deferral on a full executor, lost episodes, Redis down."""

from __future__ import annotations

import time

import fakeredis
import pytest
import redis as redis_lib
from fastapi.testclient import TestClient
from gateway_fakes import queued_task

from adaptpnp.benchmarks import get as get_benchmark
from adaptpnp.contracts import ErrorCode, ErrorInfo, JobKind, Status, Task
from services.common.clients import ServiceCallError
from services.gateway.app import create_app
from services.gateway.jobs.chain import first_job
from services.gateway.jobs.recovery import DeferPolicy, recorded_scene, retry_redis
from services.gateway.queue import InlineQueue
from services.gateway.reaper import Reaper
from services.gateway.settings import GatewaySettings
from services.gateway.store import Store


def _task(task_id: str = "t1") -> Task:
    return queued_task(task_id, instruction="push the box", scene_source="benchmark", benchmark="box")


@pytest.fixture
def store() -> Store:
    return Store(fakeredis.FakeRedis(), "r")


def _created(store: Store, task_id: str = "t1") -> str:
    job = first_job(task_id)
    store.create_task(_task(task_id), get_benchmark("box").make_scene(0), job)
    return job.id


def test_a_job_with_a_live_lease_is_not_started_twice_and_a_lapsed_one_is(store: Store) -> None:
    job_id = _created(store)
    assert store.start_job(job_id, lease_token="a", lease_s=30) is not None
    assert store.start_job(job_id, lease_token="b", lease_s=30) is None, "another run holds the lease"
    store.r.delete(store.lease_key(job_id))  # the first worker died: its lease lapsed
    again = store.start_job(job_id, lease_token="b", lease_s=30)
    assert again is not None and again.runs == 2
    assert store.renew_lease(job_id, "b", 30) and not store.renew_lease(job_id, "a", 30)


def test_the_reaper_redrives_an_orphaned_running_job_then_fails_its_task(store: Store) -> None:
    job_id = _created(store)
    queue = InlineQueue()
    clock = [time.time() + 3600]  # long after the job was created: past every grace period
    reaper = Reaper(store, queue, grace_s=30, max_runs=2, pending=lambda: {}, clock=lambda: clock[0])
    store.start_job(job_id, lease_token="a", lease_s=30)
    assert reaper.run_once().redriven == [], "the lease is alive: the job is running"
    store.r.delete(store.lease_key(job_id))
    store.r.delete(f"{store.prefix}:reaper-lock")
    assert reaper.run_once().redriven == [job_id] and queue.pending() == [job_id]
    store.r.delete(f"{store.prefix}:reaper-lock")
    assert reaper.run_once().redriven == [], "a re-driven job is left alone for the grace period"
    store.start_job(job_id, lease_token="b", lease_s=30)  # the second run dies too
    store.r.delete(store.lease_key(job_id))
    clock[0] += 3600
    store.r.delete(f"{store.prefix}:reaper-lock")
    report = reaper.run_once()
    assert report.failed_tasks == ["t1"]
    task = store.require_task("t1")
    assert task.status is Status.failed and task.error is not None
    assert task.error.code is ErrorCode.service_unavailable and "started 2 times" in task.error.message
    assert store.active_task_ids() == []


def test_the_reaper_reenqueues_a_queued_job_the_broker_lost_but_not_one_it_holds(store: Store) -> None:
    job_id = _created(store)
    queue = InlineQueue()
    later = time.time() + 3600
    held = Reaper(store, queue, pending=lambda: {job_id: "queued"}, clock=lambda: later)
    assert held.run_once().redriven == []
    store.r.delete(f"{store.prefix}:reaper-lock")
    lost = Reaper(store, queue, pending=lambda: {}, clock=lambda: later)
    assert lost.run_once().redriven == [job_id]


def test_a_deferred_job_waits_in_the_store_until_due(store: Store) -> None:
    job_id = _created(store)
    store.start_job(job_id, lease_token="a", lease_s=30)
    job = store.defer_job(job_id, delay_s=5, reason="executor 429", waited_s=0)
    assert job is not None and job.status is Status.queued and job.summary["deferrals"] == 1
    assert not store.lease_alive(job_id)
    queue = InlineQueue()
    assert Reaper(store, queue).run_once().due == []
    store.r.delete(f"{store.prefix}:reaper-lock")
    assert Reaper(store, queue, clock=lambda: time.time() + 10).run_once().due == [job_id]
    assert queue.pending() == [job_id]


def test_defer_policy_is_bounded_and_only_for_transient_errors() -> None:
    policy = DeferPolicy(max_wait_s=60, base_s=2, cap_s=30)
    full = ServiceCallError(429, ErrorInfo(code=ErrorCode.service_unavailable, message="full"), service="executor")
    bad = ServiceCallError(422, ErrorInfo(code=ErrorCode.invalid_request, message="bad"), service="executor")
    assert policy.transient(full) and not policy.transient(bad)
    delays = [policy.delay(n, 0.0) for n in range(8)]
    assert all(d is not None and 1.0 <= d <= 30 for d in delays)
    assert policy.delay(3, 61.0) is None, "past max_wait_s the job fails"


def test_retry_redis_waits_for_redis_and_gives_up_after_its_bound() -> None:
    calls = []

    def flaky() -> str:
        calls.append(1)
        if len(calls) < 3:
            raise redis_lib.ConnectionError("Error 111 connecting to 127.0.0.1:1")
        return "ok"

    assert retry_redis(flaky, what="t", sleep=lambda _: None) == "ok" and len(calls) == 3

    def down() -> str:
        raise redis_lib.ConnectionError("Error 111 connecting to 127.0.0.1:1")

    with pytest.raises(redis_lib.ConnectionError):
        retry_redis(down, what="t", max_wait_s=1.0, sleep=lambda _: None)


def test_recorded_scene_puts_objects_where_the_last_step_left_them(store: Store) -> None:
    scene = get_benchmark("box").make_scene(0)
    job_id = _created(store)
    assert recorded_scene(store, "t1", scene) == (scene, 0)
    from services.gateway.jobs.chain import new_job

    store.start_job(job_id)
    ex = new_job("t1", JobKind.execute, 0, step_index=0, parent_id=job_id)
    store.finish_job(job_id, status=Status.succeeded, successors=[ex])
    store.start_job(ex.id)
    box = scene.objects[0]
    moved = box.pose.model_copy(update={"position": (box.pose.position[0] + 0.1, *box.pose.position[1:])})
    feedback = {
        "step_id": ex.id,
        "success": True,
        "object_poses": {box.name: moved.model_dump(mode="json")},
        "actions": 1,
        "sim_time_s": 1.0,
    }
    store.finish_job(ex.id, status=Status.succeeded, output={"feedback": feedback})
    world, steps = recorded_scene(store, "t1", scene)
    assert steps == 1 and world.objects[0].pose.position[0] == pytest.approx(box.pose.position[0] + 0.1)


def test_redis_down_is_a_503_that_names_no_address() -> None:
    dead = redis_lib.Redis(host="127.0.0.1", port=1, socket_connect_timeout=0.2)
    app = create_app(GatewaySettings(), redis=dead, queue=InlineQueue(), clients=object())  # type: ignore[arg-type]
    with TestClient(app, raise_server_exceptions=False) as client:
        response = client.get("/v1/tasks/abc")
    assert response.status_code == 503, response.text
    body = response.json()
    assert body["code"] == "service_unavailable"
    assert "127.0.0.1" not in response.text and ":1" not in body["detail"]


def test_a_lapsed_running_job_whose_message_a_dead_worker_holds_is_redriven(store: Store) -> None:
    """acks_late keeps a dead worker's message unacked until the visibility timeout: the lease decides."""
    job_id = _created(store)
    store.start_job(job_id, lease_token="a", lease_s=30)
    store.r.delete(store.lease_key(job_id))
    later = time.time() + 3600
    reaper = Reaper(store, InlineQueue(), pending=lambda: {job_id: "reserved"}, clock=lambda: later)
    assert reaper.run_once().redriven == [job_id]


def test_a_call_to_a_service_still_starting_is_retried_with_backoff_then_fails_clearly() -> None:
    import httpx

    from services.common.clients import PlannerClient

    attempts = []

    def handler(request: httpx.Request) -> httpx.Response:
        attempts.append(request.url.path)
        if len(attempts) < 3:
            raise httpx.ConnectError("connection refused", request=request)
        return httpx.Response(200, json={"status": "ok", "checks": {}})

    client = PlannerClient("http://planner.test", transport=httpx.MockTransport(handler))
    client.retries, client.backoff_s = 3, 0.01
    assert client._request("GET", "/v1/anything").json() == {"status": "ok", "checks": {}}
    assert len(attempts) == 3, "two refused connections, then the answer"
    attempts.clear()
    client.retries = 1
    with pytest.raises(ServiceCallError) as info:
        client._request("GET", "/v1/anything")
    assert info.value.error.code is ErrorCode.service_unavailable and len(attempts) == 2
    attempts.clear()
    with pytest.raises(ServiceCallError):
        client.healthz()
    assert len(attempts) == 1, "a health probe reports the state now: no retry"
