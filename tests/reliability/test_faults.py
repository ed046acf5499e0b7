"""Faults on the real stack: Redis killed and restarted mid execute job (with and without append-only
persistence), the episodes worker's main process SIGKILLed and the stack restarted.

Each test asserts that every task reaches a final state (or, when Redis lost it, a clear 404), that no job
is duplicated, and that no executor episode is left behind. The measured times go to docs/reliability.md.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import psutil
import pytest
import redis

from tests.reliability.stack import BOX, RedisServer, Stack, assert_no_duplicates, live_episodes, wait_terminal

pytestmark = pytest.mark.slow


def _running_job(r: redis.Redis, prefix: str, kind: str, timeout_s: float = 180.0) -> str:
    """Wait until a job of ``kind`` holds a lease (it is running); its id."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for key in r.scan_iter(f"{prefix}:lease:*"):
            job_id = key.decode().rsplit(":", 1)[1]
            raw = r.get(f"{prefix}:job:{job_id}")
            if raw and json.loads(raw)["kind"] == kind:
                return job_id
        time.sleep(0.05)
    raise AssertionError(f"no {kind} job ran within {timeout_s} s")


def _no_episodes_within(stack: Stack, timeout_s: float) -> float:
    t0 = time.monotonic()
    while live_episodes(stack):
        assert time.monotonic() - t0 < timeout_s, f"executor episodes left behind: {live_episodes(stack)}"
        time.sleep(1.0)
    return time.monotonic() - t0


@pytest.fixture
def dirs(tmp_path: Path) -> Iterator[tuple[Path, Path, Path]]:
    paths = tuple(tmp_path / d for d in ("redis", "logs", "artifacts"))
    for p in paths:
        p.mkdir()
    yield paths  # type: ignore[misc]


@pytest.mark.parametrize("aof", [True, False], ids=["append-only", "no-persistence"])
def test_redis_killed_and_restarted_mid_execute_job(dirs: tuple[Path, Path, Path], aof: bool) -> None:
    server = RedisServer(dirs[0], aof=aof)
    server.start()
    stack = Stack(server.url, dirs[1], dirs[2])
    try:
        stack.start()
        with httpx.Client(base_url=stack.gateway, timeout=30) as client:
            task_id = client.post("/v1/tasks", json=BOX).json()["task_id"]
            _running_job(redis.Redis.from_url(server.url), stack.prefix, "execute")
            server.kill()
            down = client.get(f"/v1/tasks/{task_id}")
            assert down.status_code == 503 and down.json()["code"] == "service_unavailable", down.text
            assert str(server.port) not in down.text, "the answer names Redis's address"
            time.sleep(1.0)
            server.start()
            back = time.monotonic()
            if aof:
                task = wait_terminal(client, [task_id], 60)[task_id]
                to_final = time.monotonic() - back
                assert task["status"] in ("succeeded", "failed"), task
                assert task["status"] == "succeeded" or task["error"]["message"], task
                assert_no_duplicates(client, task_id)
            else:
                lost = client.get(f"/v1/tasks/{task_id}")
                to_final = time.monotonic() - back
                assert lost.status_code == 404 and "lost" in lost.json()["detail"], lost.text
            cleaned = _no_episodes_within(stack, 90)
        print(
            f"\n[reliability] Redis SIGKILL + restart mid execute ({'append-only' if aof else 'no persistence'}): "
            f"task {'final' if aof else 'answered 404 lost'} {to_final:.1f} s after Redis came back; "
            f"no episode left {cleaned:.1f} s after that"
        )
    finally:
        stack.stop()
        server.stop()


def _worker_main(stack: Stack) -> psutil.Process:
    procs = stack.find("services.gateway.worker")
    pids = {p.pid for p in procs}
    mains = [p for p in procs if p.ppid() not in pids]
    assert mains, "no episodes worker"
    return mains[0]


def test_episodes_worker_sigkilled_and_stack_restarted(dirs: tuple[Path, Path, Path]) -> None:
    server = RedisServer(dirs[0], aof=True)
    server.start()
    stack = Stack(server.url, dirs[1], dirs[2])
    try:
        stack.start()
        with httpx.Client(base_url=stack.gateway, timeout=30) as client:
            task_id = client.post("/v1/tasks", json=BOX).json()["task_id"]
            _running_job(redis.Redis.from_url(server.url), stack.prefix, "execute")
            _worker_main(stack).kill()
            stack.wait_exit(90)  # adaptpnp up stops the whole stack when a process dies
            stack.start()
            back = time.monotonic()
            task = wait_terminal(client, [task_id], 120)[task_id]
            to_final = time.monotonic() - back
            assert task["status"] in ("succeeded", "failed"), task
            if task["status"] == "failed":
                assert task["error"]["code"] and task["error"]["message"], task
            jobs = assert_no_duplicates(client, task_id)
            runs = max(j["runs"] for j in jobs if j["kind"] == "execute")
            cleaned = _no_episodes_within(stack, 60)
        print(
            f"\n[reliability] episodes worker SIGKILL mid execute, stack restarted (ready in {stack.ready_s:.1f} s): "
            f"task {task['status']} {to_final:.1f} s after the restart; the execute job ran {runs} times; "
            f"no episode left {cleaned:.1f} s after that"
        )
    finally:
        stack.stop()
        server.stop()
