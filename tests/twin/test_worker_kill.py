"""Real Celery twin workers on a private Redis: readiness, the kill test, and a clear timeout.

A private ``redis-server`` on a free loopback port (no persistence) and a real prefork worker
(``celery -A services.twin.worker worker -Q twin -c 2 --pool prefork``) are started for this
module and torn down afterwards, even when a test fails. The shared Redis at 6379 is never touched.
"""

from __future__ import annotations

import contextlib
import gc
import json
import os
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import redis
from fastapi.testclient import TestClient
from twin_factories import clutter_scene, push_request

from adaptpnp.contracts import ErrorCode, Health
from services.twin.app import create_app
from services.twin.pipeline import InlineRunner, evaluate_all, finish, make_chunks, sample
from services.twin.settings import TwinSettings
from services.twin.types import TwinError
from services.twin.worker import CeleryRunner, ping_workers, running_pattern
from tests.helpers import private_redis

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
#: The worker command line of the brief, as the README and ``adaptpnp up`` run it.
WORKER_COMMAND = [sys.executable, "-m", "celery", "-A", "services.twin.worker", "worker", "-Q", "twin"]
WORKER_COMMAND += ["-c", "2", "--pool", "prefork"]


def _stop(proc: subprocess.Popen, grace_s: float = 10.0) -> None:
    """Stop a process and its whole process group: SIGTERM, then SIGKILL after ``grace_s``."""
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    try:
        proc.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=5)


class Stack:
    """The private Redis and worker of this module."""

    def __init__(self, settings: TwinSettings, redis_client: redis.Redis, worker: subprocess.Popen, log: Path) -> None:
        self.settings = settings
        self.redis = redis_client
        self.worker = worker
        self.log = log
        self.runner = CeleryRunner.from_settings(settings)


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    tmp = tmp_path_factory.mktemp("twin-celery")
    prefix = f"twin-kill-{uuid.uuid4().hex[:8]}"
    with private_redis() as url:
        client = redis.Redis.from_url(url, socket_timeout=2)
        settings = TwinSettings(
            mode="celery", redis_url=url, key_prefix=prefix, gather_timeout_s=120, readiness_timeout_s=1.0
        )
        env = {**os.environ, "TWIN_REDIS_URL": url, "TWIN_KEY_PREFIX": prefix, "TWIN_MODE": "celery"}
        env.pop("REDIS_URL", None)
        log = tmp / "worker.log"
        worker = subprocess.Popen(
            [*WORKER_COMMAND, "-n", f"{prefix}@%h", "--without-gossip", "--without-mingle", "--loglevel", "INFO"],
            cwd=ROOT,
            env=env,
            stdout=log.open("w"),
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        try:
            s = Stack(settings, client, worker, log)
            deadline = time.monotonic() + 60
            while not ping_workers(s.runner.app, 1.0):
                if worker.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"twin worker did not come up; its log:\n{log.read_text()[-3000:]}")
            yield s
        finally:
            gc.collect()  # pending AsyncResults unsubscribe on collection: let them while Redis still runs
            _stop(worker)


def _running(stack: Stack) -> dict[str, dict]:
    out = {}
    for key in stack.redis.scan_iter(match=running_pattern(stack.settings.key_prefix)):
        raw = stack.redis.get(key)
        if raw is not None:
            out[key.decode()] = json.loads(raw)
    return out


def test_readyz_with_a_live_worker(stack: Stack) -> None:
    client = TestClient(create_app(stack.settings))
    r = client.get("/readyz")
    assert r.status_code == 200, r.text
    health = Health.model_validate(r.json())
    assert health.checks["redis"] == "ok" and health.checks["workers"].startswith("ok: 1")


def test_sampling_through_workers_matches_inline(stack: Stack) -> None:
    req = push_request(n_candidates=96, chunk_size=16, render=True, position_radius_m=0.03)
    via_http = TestClient(create_app(stack.settings)).post("/v1/sample", json=req.model_dump(mode="json"))
    assert via_http.status_code == 200, via_http.text
    inline = sample(req, InlineRunner())
    got = via_http.json()
    assert got["chunks"] == 6 and got["n_sampled"] == 96
    assert [c["sample_id"] for c in got["candidates"]] == [c.sample_id for c in inline.candidates]
    for a, b in zip(got["candidates"], inline.candidates, strict=True):
        assert a["pose"]["position"] == pytest.approx(b.pose.position, abs=1e-9)
        assert a["image"]["data"] == b.image.data  # the same render: the API process draws the prompts
    assert _running(stack) == {}  # records are removed when chunks end


def test_killed_worker_process_mid_job_still_completes_exactly_once(stack: Stack) -> None:
    # six objects and 4096 candidates in 16 chunks of 256: several seconds of work on two processes
    req = push_request(
        clutter_scene(), n_candidates=4096, chunk_size=256, position_radius_m=0.05, yaw_range_rad=0.8, seed=5
    )
    with ThreadPoolExecutor(max_workers=1) as pool:
        job = pool.submit(evaluate_all, req, stack.runner)
        killed: dict | None = None
        deadline = time.monotonic() + 60
        while killed is None and not job.done():
            assert time.monotonic() < deadline, "no twin:running:* record appeared within 60 s"
            for record in _running(stack).values():
                # a chunk past the first few, started moments ago (a chunk takes far longer): surely mid-task
                if record["first_sample_id"] >= 3 * req.chunk_size and time.time() - record["started_at"] < 0.1:
                    os.kill(record["pid"], signal.SIGKILL)
                    killed = record
                    break
            else:
                time.sleep(0.002)
        assert killed is not None, "the job finished before a worker process could be killed"
        evaluation = job.result(timeout=180)

    # every sample id evaluated exactly once (merge checks it), one result per chunk task
    assert [o.sample_id for o in evaluation.outcomes] == list(range(req.n_candidates))
    assert len(evaluation.chunks) == len(make_chunks(req.n_candidates, req.chunk_size))
    assert len({c.task_id for c in evaluation.chunks}) == len(evaluation.chunks)
    redone = next(c for c in evaluation.chunks if c.task_id == killed["task_id"])
    assert redone.pid != killed["pid"], "the killed chunk must have been evaluated again by another process"
    # the chunks ran on at least two processes (which ones take the redelivered chunk depends on timing)
    assert len({c.pid for c in evaluation.chunks}) >= 2
    assert stack.worker.poll() is None, "the worker (its main process) must survive the loss of a child"

    # the same candidates as an inline run of the same request
    via_workers = finish(req, evaluation)
    inline = sample(req, InlineRunner())
    assert via_workers.n_feasible == inline.n_feasible and via_workers.rejected == inline.rejected
    assert [c.sample_id for c in via_workers.candidates] == [c.sample_id for c in inline.candidates]
    for a, b in zip(via_workers.candidates, inline.candidates, strict=True):
        assert a.pose.position == pytest.approx(b.pose.position, abs=1e-9)
        assert a.pose.orientation == pytest.approx(b.pose.orientation, abs=1e-9)
        assert a.score == pytest.approx(b.score, abs=1e-9)
    assert _running(stack) == {}  # the redelivered run rewrote and removed the killed chunk's record


def test_gather_times_out_clearly_without_workers_on_the_queue(stack: Stack) -> None:
    runner = CeleryRunner.from_settings(stack.settings.model_copy(update={"queue": "twin-nobody"}))
    runner.gather_timeout_s = 1.5
    req = push_request(n_candidates=8, chunk_size=4)
    t0 = time.monotonic()
    with pytest.raises(TwinError) as err:
        sample(req, runner)
    assert time.monotonic() - t0 < 15
    assert err.value.code is ErrorCode.timeout and err.value.status == 504
    assert "0 of 2 twin chunk tasks finished" in err.value.message
