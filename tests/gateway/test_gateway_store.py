"""Store: atomic multi-key writes, idempotency keys, job lifecycle, event streams (on fakeredis)."""

from __future__ import annotations

import threading
import time

import fakeredis
import pytest
from gateway_fakes import make_scene, queued_task

from adaptpnp.contracts import ErrorCode, ErrorInfo, JobKind, Status
from services.gateway.jobs.chain import first_job, new_job
from services.gateway.store import (
    IdempotencyConflictError,
    Store,
    TaskFinishedError,
    TaskNotFoundError,
    TaskUpdate,
)


@pytest.fixture
def server() -> fakeredis.FakeServer:
    return fakeredis.FakeServer()


@pytest.fixture
def redis(server: fakeredis.FakeServer) -> fakeredis.FakeRedis:
    return fakeredis.FakeRedis(server=server)


@pytest.fixture
def store(redis: fakeredis.FakeRedis) -> Store:
    return Store(redis, "s")


def keys(redis: fakeredis.FakeRedis) -> set[str]:
    return {k.decode() for k in redis.keys("*")}


def test_create_task_writes_task_scene_job_and_events_together(store: Store, redis: fakeredis.FakeRedis) -> None:
    task, job = queued_task(), first_job("task-1")
    assert store.create_task(task, make_scene(), job) == ("task-1", True)
    assert keys(redis) == {
        "s:active",  # the unfinished tasks, the reaper's work list
        "s:task:task-1",
        "s:task:task-1:scene",
        "s:task:task-1:jobs",
        "s:task:task-1:events",
        f"s:job:{job.id}",
    }
    assert store.get_task("task-1") == task
    assert store.get_scene("task-1") == make_scene()
    assert [j.id for j in store.list_jobs("task-1")] == [job.id]
    assert [e.type for e in store.read_events("task-1")] == ["task.queued", "job.queued"]


def test_idempotency_same_body_returns_the_task_and_writes_nothing(store: Store, redis: fakeredis.FakeRedis) -> None:
    store.create_task(queued_task("a"), make_scene(), first_job("a"), idempotency_key="k1", request_hash="h1")
    before = keys(redis)
    snapshot = {k: redis.type(k) for k in before}
    again = store.create_task(queued_task("b"), make_scene(), first_job("b"), idempotency_key="k1", request_hash="h1")
    assert again == ("a", False)
    assert keys(redis) == before
    assert {k: redis.type(k) for k in before} == snapshot
    assert store.get_task("b") is None


def test_idempotency_different_body_is_a_conflict_and_writes_nothing(store: Store, redis: fakeredis.FakeRedis) -> None:
    store.create_task(queued_task("a"), make_scene(), first_job("a"), idempotency_key="k1", request_hash="h1")
    before = keys(redis)
    with pytest.raises(IdempotencyConflictError, match="task a"):
        store.create_task(queued_task("b"), make_scene(), first_job("b"), idempotency_key="k1", request_hash="h2")
    assert keys(redis) == before


def test_concurrent_creates_with_one_key_make_one_task(
    store: Store, redis: fakeredis.FakeRedis, server: fakeredis.FakeServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A writer that claims the key between our read and EXEC makes our transaction retry, not double-write."""
    other = Store(fakeredis.FakeRedis(server=server), "s")
    original = Store._xadd
    raced = []

    def racing_xadd(self, pipe, *args, **kwargs):
        if not raced:
            raced.append(True)
            winner = queued_task("winner")
            other.create_task(winner, make_scene(), first_job("winner"), idempotency_key="k", request_hash="h")
        return original(self, pipe, *args, **kwargs)

    monkeypatch.setattr(Store, "_xadd", racing_xadd)
    loser = queued_task("loser")
    result = store.create_task(loser, make_scene(), first_job("loser"), idempotency_key="k", request_hash="h")
    assert result == ("winner", False)
    assert raced == [True]
    assert store.get_task("loser") is None
    assert not any("loser" in k for k in keys(redis))


def test_start_job_marks_job_and_task_running_and_counts_runs(store: Store) -> None:
    job = first_job("task-1")
    store.create_task(queued_task(), make_scene(), job)
    started = store.start_job(job.id)
    assert started is not None and started.status is Status.running and started.runs == 1
    assert store.require_task("task-1").status is Status.running
    again = store.start_job(job.id)  # a redelivery while "running": the worker was lost
    assert again is not None and again.runs == 2
    types = [e.type for e in store.read_events("task-1")]
    assert types == ["task.queued", "job.queued", "task.running", "job.started", "job.started"]


def test_finish_job_creates_successors_once(store: Store) -> None:
    job = first_job("task-1")
    store.create_task(queued_task(), make_scene(), job)
    store.start_job(job.id)
    succ = new_job("task-1", JobKind.sample, 0, step_index=0, parent_id=job.id)
    first = store.finish_job(job.id, status=Status.succeeded, summary={"plan": ["push(box)"]}, successors=[succ])
    assert first.applied and first.enqueue == [succ.id]
    second = store.finish_job(job.id, status=Status.failed, successors=[succ])
    assert not second.applied
    assert second.job.status is Status.succeeded  # the first finisher wins
    assert second.enqueue == [succ.id]  # still queued: may be enqueued again, harmlessly
    assert store.job_ids("task-1") == [job.id, succ.id]
    assert [j.id for j in store.successors(job.id)] == [succ.id]


def test_finish_job_terminal_task_update_emits_one_terminal_event(store: Store) -> None:
    job = first_job("task-1")
    store.create_task(queued_task(), make_scene(), job)
    store.start_job(job.id)
    error = ErrorInfo(code=ErrorCode.planner_error, message="boom")
    update = TaskUpdate(status=Status.failed, error=error)
    store.finish_job(job.id, status=Status.failed, error=error, task_update=update)
    task = store.require_task("task-1")
    assert task.status is Status.failed and task.error == error
    assert [e.type for e in store.read_events("task-1")][-2:] == ["job.failed", "task.failed"]
    assert store.r.ttl(store.events_key("task-1")) > 0


def test_cancelled_task_cancels_its_next_job_and_creates_no_successor(store: Store) -> None:
    job = first_job("task-1")
    store.create_task(queued_task(), make_scene(), job)
    assert store.cancel_task("task-1").status is Status.cancelled
    assert store.cancel_task("task-1").status is Status.cancelled  # idempotent
    assert store.start_job(job.id) is None
    assert store.get_job(job.id).status is Status.cancelled
    with pytest.raises(TaskNotFoundError):
        store.cancel_task("nope")


def test_cancel_of_a_finished_task_is_refused(store: Store) -> None:
    store.create_task(queued_task(), make_scene(), first_job("task-1"))
    store.fail_task("task-1", ErrorInfo(code=ErrorCode.internal_error, message="x"))
    with pytest.raises(TaskFinishedError, match="already finished"):
        store.cancel_task("task-1")


def test_read_events_resumes_after_an_id_and_blocks_for_new_ones(store: Store) -> None:
    store.create_task(queued_task(), make_scene(), first_job("task-1"))
    events = store.read_events("task-1")
    assert [e.type for e in store.read_events("task-1", events[0].id)] == ["job.queued"]
    assert store.read_events("task-1", events[-1].id) == []
    assert store.read_events("task-1", events[-1].id, block_ms=50) == []

    def later() -> None:
        time.sleep(0.2)
        store.add_event("task-1", "task.progress", data={"message": "hello"})

    threading.Thread(target=later).start()
    t0 = time.monotonic()
    new = store.read_events("task-1", events[-1].id, block_ms=5000)
    assert time.monotonic() - t0 < 4
    assert [(e.type, e.data) for e in new] == [("task.progress", {"message": "hello"})]
    assert new[0].id > events[-1].id
