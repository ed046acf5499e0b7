"""Capacity and streams on the real stack: 20 Box tasks at once, executor memory after the burst, 100 SSE clients.

``adaptpnp up`` on a private Redis. Numbers go to docs/reliability.md (printed with ``-s``).
"""

from __future__ import annotations

import statistics
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

from tests.reliability.stack import BOX, RedisServer, Stack, assert_no_duplicates, live_episodes, wait_terminal

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    server = RedisServer(tmp_path_factory.mktemp("redis"), aof=False)
    server.start()
    s = Stack(server.url, tmp_path_factory.mktemp("logs"), tmp_path_factory.mktemp("artifacts"))
    try:
        s.start()
        yield s
    finally:
        s.stop()
        server.stop()


def _rss_mb(stack: Stack) -> float:
    return stack.executor_process().memory_info().rss / 2**20


def test_twenty_concurrent_box_tasks_all_succeed_and_executor_memory_returns(stack: Stack) -> None:
    n = 20
    with httpx.Client(base_url=stack.gateway, timeout=30) as client:
        warm = client.post("/v1/tasks", json=BOX).json()["task_id"]  # loads meshes once, so the baseline is warm
        wait_terminal(client, [warm], 180)
        time.sleep(1.0)
        before = _rss_mb(stack)
        t0 = time.monotonic()
        with ThreadPoolExecutor(n) as pool:
            answers = list(pool.map(lambda _: client.post("/v1/tasks", json=BOX), range(n)))
        assert all(a.status_code == 202 for a in answers), [a.text for a in answers if a.status_code != 202]
        ids = [a.json()["task_id"] for a in answers]
        finished: dict[str, float] = {}

        def watch() -> None:
            while len(finished) < n and time.monotonic() - t0 < 600:
                for task_id in ids:
                    if task_id not in finished:
                        status = client.get(f"/v1/tasks/{task_id}").json()["status"]
                        if status in ("succeeded", "failed", "cancelled"):
                            finished[task_id] = time.monotonic() - t0
                time.sleep(0.5)

        watcher = threading.Thread(target=watch)
        watcher.start()
        tasks = wait_terminal(client, ids, 600)
        watcher.join()
        wall = time.monotonic() - t0
        statuses = [t["status"] for t in tasks.values()]
        failures = [t.get("error") for t in tasks.values() if t["status"] != "succeeded"]
        assert statuses.count("succeeded") == n, f"{statuses.count('succeeded')}/{n} succeeded: {failures[:3]}"
        for task_id in ids:
            jobs = assert_no_duplicates(client, task_id)
            assert all(j["status"] in ("succeeded", "failed", "cancelled") for j in jobs)
        deadline = time.monotonic() + 30
        while live_episodes(stack) and time.monotonic() < deadline:
            time.sleep(0.5)
        assert live_episodes(stack) == [], "every finished task's episode is deleted"
        time.sleep(1.0)
        after = _rss_mb(stack)
    latencies = sorted(finished.values())
    p95 = latencies[int(0.95 * (len(latencies) - 1))]
    print(
        f"\n[reliability] {n} concurrent Box tasks: {n}/{n} succeeded in {wall:.1f} s; task latency median "
        f"{statistics.median(latencies):.1f} s p95 {p95:.1f} s; executor RSS {before:.0f} MB before, {after:.0f} MB "
        f"after ({100 * (after - before) / before:+.0f}%)"
    )
    assert after <= before * 1.2, f"executor RSS {before:.0f} MB -> {after:.0f} MB after the burst"


def test_healthz_stays_fast_with_100_open_event_streams(stack: Stack) -> None:
    n = 100
    with httpx.Client(base_url=stack.gateway, timeout=30) as client:
        slow = BOX | {"options": {"n_candidates": 2048}}
        task_id = client.post("/v1/tasks", json=slow).json()["task_id"]
        baseline = []
        for _ in range(30):
            t = time.perf_counter()
            assert client.get("/healthz").status_code == 200
            baseline.append(time.perf_counter() - t)
        opened = threading.Semaphore(0)
        stop = threading.Event()

        def follow() -> None:
            url = f"{stack.gateway}/v1/tasks/{task_id}/events"
            with httpx.Client(timeout=httpx.Timeout(10.0, read=300.0)) as c, c.stream("GET", url) as r:
                opened.release()
                for _ in r.iter_lines():
                    if stop.is_set():
                        return

        threads = [threading.Thread(target=follow, daemon=True) for _ in range(n)]
        for th in threads:
            th.start()
        for _ in range(n):
            assert opened.acquire(timeout=60), "an event stream did not open"
        time.sleep(2.0)
        samples = []
        for _ in range(100):
            t = time.perf_counter()
            assert client.get("/healthz").status_code == 200
            samples.append(time.perf_counter() - t)
            time.sleep(0.02)
        t = time.perf_counter()
        posted = client.post("/v1/tasks", json=BOX)
        post_s = time.perf_counter() - t
        assert posted.status_code == 202
        stop.set()
        client.post(f"/v1/tasks/{task_id}/cancel")
        client.post(f"/v1/tasks/{posted.json()['task_id']}/cancel")
    samples.sort()
    p50, p95 = samples[len(samples) // 2], samples[int(0.95 * (len(samples) - 1))]
    print(
        f"\n[reliability] /healthz with {n} open SSE streams: p50 {1000 * p50:.1f} ms p95 {1000 * p95:.1f} ms "
        f"(no streams: p50 {1000 * sorted(baseline)[15]:.1f} ms); POST /v1/tasks {1000 * post_s:.0f} ms"
    )
    assert p95 < 0.05, f"/healthz p95 {1000 * p95:.0f} ms with {n} streams"


@pytest.mark.soak
def test_fifty_tasks_at_once_all_reach_a_final_state_none_evicted(stack: Stack) -> None:
    n = 50
    with httpx.Client(base_url=stack.gateway, timeout=60) as client:
        t0 = time.monotonic()
        with ThreadPoolExecutor(25) as pool:
            answers = list(pool.map(lambda _: client.post("/v1/tasks", json=BOX), range(n)))
        accepted = [a.json()["task_id"] for a in answers if a.status_code == 202]
        refused = [a for a in answers if a.status_code != 202]
        assert all(a.status_code == 429 for a in refused), [a.text for a in refused]
        tasks = wait_terminal(client, accepted, 1200)
        wall = time.monotonic() - t0
        statuses = [t["status"] for t in tasks.values()]
        errors = [t["error"]["message"] for t in tasks.values() if t.get("error")]
        assert not any("evicted" in e for e in errors), errors[:3]
        for task_id in accepted:
            assert_no_duplicates(client, task_id)
        deferrals = sum(
            int(j["summary"].get("deferrals", 0))
            for task_id in accepted
            for j in client.get(f"/v1/tasks/{task_id}/jobs").json()["jobs"]
        )
    print(
        f"\n[reliability] {n} tasks at once: {len(accepted)} accepted, {len(refused)} refused 429; "
        f"{statuses.count('succeeded')} succeeded, {statuses.count('failed')} failed in {wall:.0f} s; "
        f"{deferrals} job deferrals waiting for an executor slot"
    )
