"""The distributed stack, for real: ``adaptpnp up`` against a private Redis, tasks over HTTP, SSE, a killed worker.

Starts the actual command as a subprocess (four uvicorn services, a Celery episode worker and a
Celery twin worker pool), so this is what a lab would run.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from collections.abc import Iterator

import httpx
import psutil
import pytest

from tests.helpers import UpStack, private_redis

pytestmark = pytest.mark.slow

TERMINAL = {"succeeded", "failed", "cancelled"}


RunningStack = UpStack


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[UpStack]:
    log_dir = tmp_path_factory.mktemp("stack-logs")
    artifacts = tmp_path_factory.mktemp("artifacts")
    with private_redis() as redis_url:
        running = UpStack(redis_url, log_dir, artifacts, label="test", twin_workers=2)
        try:
            running.start(timeout_s=120)
        except AssertionError as exc:
            pytest.fail(str(exc))
        try:
            yield running
        finally:
            running.stop()


def _wait_terminal(client: httpx.Client, task_id: str, timeout_s: float = 300) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        task = client.get(f"/v1/tasks/{task_id}").json()
        if task["status"] in TERMINAL:
            return task
        time.sleep(0.5)
    raise AssertionError(f"task {task_id} not finished after {timeout_s} s")


def _collect_sse(url: str, out: list[tuple[float, dict]], done: threading.Event) -> None:
    with httpx.Client(timeout=httpx.Timeout(10.0, read=120.0)) as c, c.stream("GET", url) as r:
        event: dict = {}
        for line in r.iter_lines():
            if line.startswith("event:"):
                event["event"] = line.split(":", 1)[1].strip()
            elif line.startswith("data:"):
                event["data"] = json.loads(line.split(":", 1)[1])
            elif line.startswith("id:"):
                event["id"] = line.split(":", 1)[1].strip()
            elif line == "" and event:
                out.append((time.monotonic(), event))
                event = {}
    done.set()


def test_box_task_succeeds_through_the_distributed_stack(stack: RunningStack) -> None:
    with httpx.Client(base_url=stack.gateway, timeout=30) as client:
        r = client.post(
            "/v1/tasks",
            json={"instruction": "Move the box to the target pose.", "scene": {"benchmark": "box", "seed": 0}},
        )
        assert r.status_code == 202, r.text
        task_id = r.json()["task_id"]
        events: list[tuple[float, dict]] = []
        done = threading.Event()
        threading.Thread(
            target=_collect_sse, args=(f"{stack.gateway}/v1/tasks/{task_id}/events", events, done), daemon=True
        ).start()
        task = _wait_terminal(client, task_id)
        finished_at = time.monotonic()
        assert task["status"] == "succeeded", f"{task}\n{stack.logs()}"
        assert task["result"]["success"] is True
        assert task["result"]["position_error_m"] < 0.03
        jobs = client.get(f"/v1/tasks/{task_id}/jobs").json()["jobs"]
        assert {j["task_id"] for j in jobs} == {task_id}
        assert {"plan", "sample", "select", "execute"} <= {j["kind"] for j in jobs}
        assert all(j["status"] == "succeeded" for j in jobs if j["attempt"] == task["attempt"]), jobs
        assert done.wait(30), "the event stream did not end after the task finished"
    types = [e["event"] for _, e in events]
    assert "job.started" in types and types[-1] == "task.succeeded", types
    # events arrived while the task ran, not all at the end
    assert events[0][0] < finished_at - 0.5


def test_killed_twin_worker_mid_sampling_still_completes_without_duplicate_jobs(stack: RunningStack) -> None:
    with httpx.Client(base_url=stack.gateway, timeout=30) as client:
        body = {
            "instruction": "Move the box to the target pose.",
            "scene": {"benchmark": "box", "seed": 1},
            "options": {"n_candidates": 1536},
        }
        task_id = client.post("/v1/tasks", json=body).json()["task_id"]
        killed = None
        deadline = time.monotonic() + 240
        while killed is None and time.monotonic() < deadline:
            for key in stack.redis.scan_iter(f"{stack.prefix}:twin:running:*"):
                raw = stack.redis.get(key)
                if raw:
                    pid = int(json.loads(raw)["pid"])
                    os.kill(pid, signal.SIGKILL)
                    killed = pid
                    break
            time.sleep(0.05)
        assert killed is not None, "never saw a twin chunk running"
        task = _wait_terminal(client, task_id)
        assert task["status"] == "succeeded", f"{task}\n{stack.logs()}"
        jobs = client.get(f"/v1/tasks/{task_id}/jobs").json()["jobs"]
        ids = [j["id"] for j in jobs]
        assert len(ids) == len(set(ids))
        keys = [(j["kind"], j["attempt"], j["step_index"]) for j in jobs]
        assert len(keys) == len(set(keys)), f"duplicate jobs: {keys}"
        assert not psutil.pid_exists(killed) or psutil.Process(killed).status() == psutil.STATUS_ZOMBIE


def test_up_stops_every_process_on_sigterm(stack: RunningStack) -> None:
    children = psutil.Process(stack.proc.pid).children(recursive=True)
    assert len(children) >= 6
    stack.proc.send_signal(signal.SIGTERM)
    assert stack.proc.wait(timeout=40) == 0
    _, alive = psutil.wait_procs(children, timeout=10)
    assert not alive, f"still running after SIGTERM: {[p.pid for p in alive]}"
