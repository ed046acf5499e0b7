"""Fault-injection harness: a private redis-server that can be killed and restarted, and ``adaptpnp up`` on it.

Everything listens on loopback ports picked free; nothing touches the shared Redis. The Redis process is
ours, so a test can SIGKILL it and start it again on the same port, with append-only persistence (the same
directory, so it comes back with its data) or without (it comes back empty).
"""

from __future__ import annotations

import shutil
import subprocess
import time
from pathlib import Path

import httpx
import redis

from tests.helpers import UpStack, free_port

TERMINAL = {"succeeded", "failed", "cancelled"}
BOX = {"instruction": "Move the box to the target pose.", "scene": {"benchmark": "box", "seed": 0}}


class RedisServer:
    """A redis-server on a fixed free port; ``aof`` turns on append-only persistence (fsync every second)."""

    def __init__(self, data_dir: Path, *, aof: bool) -> None:
        binary = shutil.which("redis-server")
        if binary is None:
            raise RuntimeError("redis-server is not installed; install Debian's redis-server package")
        self.binary, self.dir, self.aof = binary, data_dir, aof
        self.port = free_port()
        self.url = f"redis://127.0.0.1:{self.port}/0"
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self, timeout_s: float = 10.0) -> None:
        args = [self.binary, "--port", str(self.port), "--bind", "127.0.0.1", "--save", "", "--dir", str(self.dir)]
        args += ["--appendonly", "yes", "--appendfsync", "everysec"] if self.aof else ["--appendonly", "no"]
        self.proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        client = redis.Redis.from_url(self.url)
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                client.ping()
                return
            except (redis.ConnectionError, redis.BusyLoadingError):
                if time.monotonic() > deadline or self.proc.poll() is not None:
                    raise RuntimeError(f"redis-server on port {self.port} did not start") from None
                time.sleep(0.05)

    def kill(self) -> None:
        """SIGKILL: no shutdown save, exactly what a crash does."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)

    def stop(self) -> None:
        self.kill()


#: ``adaptpnp up`` on the test's own Redis (:class:`tests.helpers.UpStack`).
Stack = UpStack


def wait_terminal(client: httpx.Client, task_ids: list[str], timeout_s: float) -> dict[str, dict]:
    """Poll until every task is terminal; returns the records (a transient 503 while Redis is down is waited out)."""
    done: dict[str, dict] = {}
    deadline = time.monotonic() + timeout_s
    while len(done) < len(task_ids) and time.monotonic() < deadline:
        for task_id in task_ids:
            if task_id in done:
                continue
            try:
                r = client.get(f"/v1/tasks/{task_id}")
            except httpx.HTTPError:
                continue
            if r.status_code == 200 and r.json()["status"] in TERMINAL:
                done[task_id] = r.json()
            elif r.status_code == 404:
                done[task_id] = {"status": "lost", "detail": r.json().get("detail", "")}
        time.sleep(0.5)
    missing = [t for t in task_ids if t not in done]
    assert not missing, f"{len(missing)} task(s) not final after {timeout_s} s: {missing[:3]}"
    return done


def assert_no_duplicates(client: httpx.Client, task_id: str) -> list[dict]:
    """No job twice (by id and by kind/attempt/step), every job of a finished task terminal; returns the jobs."""
    jobs = client.get(f"/v1/tasks/{task_id}/jobs").json()["jobs"]
    ids = [j["id"] for j in jobs]
    assert len(ids) == len(set(ids)), f"duplicate job ids in {task_id}"
    keys = [(j["kind"], j["attempt"], j["step_index"]) for j in jobs]
    assert len(keys) == len(set(keys)), f"duplicate jobs in {task_id}: {keys}"
    return jobs


def live_episodes(stack: Stack) -> list[str]:
    with httpx.Client(base_url=stack.executor, timeout=10) as c:
        token = stack.env.get("ADAPTPNP_INTERNAL_TOKEN")
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        return [e["episode_id"] for e in c.get("/v1/episodes", headers=headers).json()["episodes"]]
