"""The distributed stack with API keys and an internal token, for real: ``adaptpnp up`` on a private Redis.

With ``GATEWAY_API_KEYS=k1,k2``: a POST without a key is 401, with k1 202; k2 cannot see k1's task; the
planner, twin and executor answer 401 without the internal token; a Box task with k1 succeeds end to end
(its events stream to k1). Then the leak check: no log line of any process and no Redis record written
during the run contains a key or the token.
"""

from __future__ import annotations

import json
import os
import secrets
import signal
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import httpx
import psutil
import pytest
import redis

from services.gateway.auth import key_digest, key_id
from tests.helpers import free_port, private_redis

pytestmark = pytest.mark.slow

K1 = f"k1-{secrets.token_urlsafe(24)}"
K2 = f"k2-{secrets.token_urlsafe(24)}"
TOKEN = f"tok-{secrets.token_urlsafe(32)}"
TERMINAL = {"succeeded", "failed", "cancelled"}
BOX = {"instruction": "Move the box to the target pose.", "scene": {"benchmark": "box", "seed": 0}}


class Secured:
    def __init__(self, gateway: str, ports: dict[str, int], redis_url: str, log_dir: Path, out: list[str]) -> None:
        self.out = out  # the supervisor's own output
        self.gateway = gateway
        self.ports = ports
        self.redis = redis.Redis.from_url(redis_url)
        self.log_dir = log_dir

    def url(self, service: str) -> str:
        return f"http://127.0.0.1:{self.ports[service]}"

    def logs(self) -> str:
        files = "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')}" for p in sorted(self.log_dir.glob("*.log")))
        return files + "\n--- adaptpnp up\n" + "".join(self.out)


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Secured]:
    log_dir = tmp_path_factory.mktemp("secured-logs")
    artifacts = tmp_path_factory.mktemp("secured-artifacts")
    prefix = f"sec-{uuid.uuid4().hex[:8]}"
    with private_redis() as redis_url:
        ports = {name: free_port() for name in ("gateway", "planner", "twin", "executor")}
        env = {
            **os.environ,
            "REDIS_URL": redis_url,
            "GATEWAY_KEY_PREFIX": prefix,
            "TWIN_KEY_PREFIX": prefix,
            "GATEWAY_ARTIFACT_DIR": str(artifacts),
            "GATEWAY_API_KEYS": f"{K1},{K2}",
            "ADAPTPNP_INTERNAL_TOKEN": TOKEN,
        }
        cmd = [sys.executable, "-m", "adaptpnp_cli.cli", "up", "--twin-workers", "1", "--log-dir", str(log_dir)]
        for name, port in ports.items():
            cmd += [f"--{name}-port", str(port)]
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
        lines: list[str] = []

        def pump() -> None:
            assert proc.stdout is not None
            for raw in proc.stdout:
                lines.append(raw.decode(errors="replace"))

        threading.Thread(target=pump, daemon=True).start()
        deadline = time.monotonic() + 120
        while not any("[up] ready" in line for line in lines):
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                logs = "\n".join(p.read_text(errors="replace")[-2000:] for p in log_dir.glob("*.log"))
                pytest.fail(f"adaptpnp up did not become ready:\n{''.join(lines)}\n{logs}")
            time.sleep(0.2)
        children = psutil.Process(proc.pid).children(recursive=True)
        try:
            yield Secured(f"http://127.0.0.1:{ports['gateway']}", ports, redis_url, log_dir, lines)
        finally:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=40)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
            _, alive = psutil.wait_procs(children, timeout=10)
            for p in alive:
                p.kill()


def _auth(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


def _events(url: str, key: str, out: list[str], done: threading.Event) -> None:
    with httpx.Client(timeout=httpx.Timeout(10.0, read=120.0)) as c, c.stream("GET", url, headers=_auth(key)) as r:
        out.append(f"status:{r.status_code}")
        for line in r.iter_lines():
            if line.startswith("event:"):
                out.append(line.split(":", 1)[1].strip())
    done.set()


def test_keys_owners_and_internal_tokens_on_the_real_stack(stack: Secured) -> None:
    with httpx.Client(base_url=stack.gateway, timeout=30) as gw:
        r = gw.post("/v1/tasks", json=BOX)
        assert r.status_code == 401 and r.headers["WWW-Authenticate"].startswith("Bearer")
        assert gw.post("/v1/tasks", json=BOX, headers=_auth("k1")).status_code == 401
        assert gw.get("/healthz").status_code == 200 and gw.get("/readyz").status_code == 200
        r = gw.post("/v1/tasks", json=BOX, headers=_auth(K1))
        assert r.status_code == 202, r.text
        task_id = r.json()["task_id"]
        events: list[str] = []
        done = threading.Event()
        threading.Thread(
            target=_events, args=(f"{stack.gateway}/v1/tasks/{task_id}/events", K1, events, done), daemon=True
        ).start()
        for path in (f"/v1/tasks/{task_id}", f"/v1/tasks/{task_id}/jobs", f"/v1/tasks/{task_id}/events"):
            assert gw.get(path, headers=_auth(K2)).status_code == 404, path
            assert gw.get(path).status_code == 401, path
        assert gw.post(f"/v1/tasks/{task_id}/cancel", headers=_auth(K2)).status_code == 404

        # the internal services: nothing without the token, even a well-formed request
        probes = [
            ("executor", "DELETE", f"/v1/episodes/{task_id}"),
            ("executor", "GET", f"/v1/episodes/{task_id}"),
            ("planner", "POST", "/v1/plan"),
            ("twin", "POST", "/v1/sample"),
        ]
        for service, method, path in probes:
            for headers in ({}, {"Authorization": "Bearer not-the-token"}, _auth(K1)):
                r = httpx.request(method, stack.url(service) + path, headers=headers, json={}, timeout=10)
                assert r.status_code == 401, (service, path, headers, r.text)
            assert httpx.get(stack.url(service) + "/healthz", timeout=10).status_code == 200

        deadline = time.monotonic() + 300
        while (task := gw.get(f"/v1/tasks/{task_id}", headers=_auth(K1)).json())["status"] not in TERMINAL:
            assert time.monotonic() < deadline, "the Box task did not finish in 300 s"
            time.sleep(0.5)
        assert task["status"] == "succeeded", f"{task}\n{stack.logs()[-6000:]}"
        assert task["result"]["success"] is True and task["owner"] and task["owner"] not in (K1, K2)
        jobs = gw.get(f"/v1/tasks/{task_id}/jobs", headers=_auth(K1)).json()["jobs"]
        assert {"plan", "sample", "select", "execute"} <= {j["kind"] for j in jobs}
        assert done.wait(30), "the event stream did not end"
    assert events[0] == "status:200" and events[-1] == "task.succeeded", events


def _redis_dump(client: redis.Redis) -> bytes:
    """Every key and value in the database, as bytes (strings, hashes, lists, sets, sorted sets, streams)."""
    out = []
    for key in client.scan_iter("*", count=1000):
        out.append(key)
        kind = client.type(key)
        if kind == b"string":
            out.append(client.get(key) or b"")
        elif kind == b"hash":
            out += [k + b"=" + v for k, v in client.hgetall(key).items()]
        elif kind == b"list":
            out += client.lrange(key, 0, -1)
        elif kind == b"set":
            out += list(client.smembers(key))
        elif kind == b"zset":
            out += client.zrange(key, 0, -1)
        elif kind == b"stream":
            out += [json.dumps({k.decode(): v.decode(errors="replace") for k, v in f.items()}).encode()
                    for _, f in client.xrange(key)]  # fmt: skip
    return b"\n".join(out)


def test_no_key_or_token_in_any_log_or_record(stack: Secured) -> None:
    dump = _redis_dump(stack.redis)
    assert key_id(key_digest(K1)).encode() in dump, "no record of k1's task: nothing was checked"
    logs = stack.logs()
    assert "POST /v1/tasks" in logs or "/v1/tasks" in logs, "the gateway's request log is missing"
    assert len(list(stack.log_dir.glob("*.log"))) >= 6
    for secret in (K1, K2, TOKEN):
        assert secret.encode() not in dump, "a key or the token is in a Redis record"
        leaked = [line for line in logs.splitlines() if secret in line]
        assert not leaked, f"a key or the token is in a log line: {leaked[:3]}"
