"""The distributed stack with API keys and an internal token, for real: ``adaptpnp up`` on a private Redis.

With ``GATEWAY_API_KEYS=k1,k2``: a POST without a key is 401, with k1 202; k2 cannot see k1's task; the
planner, twin and executor answer 401 without the internal token; a Box task with k1 succeeds end to end
(its events stream to k1). Then the leak check: no log line of any process and no Redis record written
during the run contains a key or the token.
"""

from __future__ import annotations

import json
import secrets
import threading
import time
from collections.abc import Iterator

import httpx
import pytest
import redis

from services.gateway.auth import key_digest, key_id
from tests.helpers import UpStack, private_redis

pytestmark = pytest.mark.slow

K1 = f"k1-{secrets.token_urlsafe(24)}"
K2 = f"k2-{secrets.token_urlsafe(24)}"
TOKEN = f"tok-{secrets.token_urlsafe(32)}"
TERMINAL = {"succeeded", "failed", "cancelled"}
BOX = {"instruction": "Move the box to the target pose.", "scene": {"benchmark": "box", "seed": 0}}


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[UpStack]:
    log_dir = tmp_path_factory.mktemp("secured-logs")
    artifacts = tmp_path_factory.mktemp("artifacts")
    with private_redis() as redis_url:
        env = {"GATEWAY_API_KEYS": f"{K1},{K2}", "ADAPTPNP_INTERNAL_TOKEN": TOKEN}
        secured = UpStack(redis_url, log_dir, artifacts, label="sec", twin_workers=1, env=env)
        try:
            secured.start(timeout_s=120)
        except AssertionError as exc:
            pytest.fail(str(exc))
        try:
            yield secured
        finally:
            secured.stop()


def _auth(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


def _events(url: str, key: str, out: list[str], done: threading.Event) -> None:
    with httpx.Client(timeout=httpx.Timeout(10.0, read=120.0)) as c, c.stream("GET", url, headers=_auth(key)) as r:
        out.append(f"status:{r.status_code}")
        for line in r.iter_lines():
            if line.startswith("event:"):
                out.append(line.split(":", 1)[1].strip())
    done.set()


def test_keys_owners_and_internal_tokens_on_the_real_stack(stack: UpStack) -> None:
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


def test_no_key_or_token_in_any_log_or_record(stack: UpStack) -> None:
    dump = _redis_dump(stack.redis)
    assert key_id(key_digest(K1)).encode() in dump, "no record of k1's task: nothing was checked"
    logs = stack.logs(tail=None)  # every line of every log, and what `adaptpnp up` printed
    assert "POST /v1/tasks" in logs or "/v1/tasks" in logs, "the gateway's request log is missing"
    assert len(list(stack.log_dir.glob("*.log"))) >= 6
    for secret in (K1, K2, TOKEN):
        assert secret.encode() not in dump, "a key or the token is in a Redis record"
        leaked = [line for line in logs.splitlines() if secret in line]
        assert not leaked, f"a key or the token is in a log line: {leaked[:3]}"
