"""Gateway API keys: 401 without a valid key on every route but the probes, one key cannot see another's tasks,
owners are key ids (never keys), idempotency keys are per API key, open mode only on loopback."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import fakeredis
import pytest
from fastapi.routing import APIRoute
from fastapi.testclient import TestClient

from services.common.auth import OPEN_PATHS, ExposureError
from services.common.clients import Clients
from services.gateway.app import create_app
from services.gateway.auth import KeyFileError, Keyring, key_digest, key_id, new_api_key, parse_key_file
from services.gateway.queue import InlineQueue
from services.gateway.settings import GatewaySettings

K1 = "k1-3b1f0c0e9d2a4c6b8e7f1a2b3c4d5e6f"
K2 = "k2-9a8b7c6d5e4f3a2b1c0d9e8f7a6b5c4d"
BODY = {"instruction": "Move the box to the target pose.", "scene": {"benchmark": "box", "seed": 0}}
SAMPLE_PARAMS = {"task_id": "00000000-0000-0000-0000-000000000000"}


def _app(redis: Any, **settings: Any) -> Any:
    s = GatewaySettings(key_prefix="sec", **settings)
    clients = Clients.from_urls("http://planner.invalid", "http://twin.invalid", "http://executor.invalid")
    return create_app(s, redis=redis, queue=InlineQueue(), clients=clients)  # jobs are never drained here


@pytest.fixture
def redis() -> fakeredis.FakeRedis:
    return fakeredis.FakeRedis()


@pytest.fixture
def client(redis: fakeredis.FakeRedis) -> Iterator[TestClient]:
    with TestClient(_app(redis, api_keys=f"{K1}, {K2}", rate_limit_per_min=0, max_active_tasks=0)) as c:
        yield c


def _auth(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


def _secured_routes(app: Any) -> list[APIRoute]:
    return [r for r in app.routes if isinstance(r, APIRoute) and r.path not in OPEN_PATHS]


def _call(c: TestClient, route: APIRoute, headers: dict[str, str]) -> Any:
    path = route.path.format(**SAMPLE_PARAMS)
    method = sorted(route.methods)[0]
    return c.request(method, path, headers=headers, json=BODY if method == "POST" else None)


def test_every_route_but_the_probes_needs_a_key(client: TestClient) -> None:
    routes = _secured_routes(client.app)
    assert {r.path for r in routes} >= {"/v1/tasks", "/v1/tasks/{task_id}", "/v1/tasks/{task_id}/events"}
    for route in routes:
        for headers, challenge in (
            ({}, 'Bearer realm="adaptpnp"'),
            (_auth("not-a-key"), 'Bearer realm="adaptpnp", error="invalid_token"'),
            ({"Authorization": f"Basic {K1}"}, 'Bearer realm="adaptpnp"'),
        ):
            r = _call(client, route, headers)
            assert r.status_code == 401, (route.path, headers, r.text)
            assert r.headers["WWW-Authenticate"] == challenge
            problem = r.json()
            assert problem["code"] == "unauthorized" and "GATEWAY_API_KEYS" in problem["detail"]
    assert client.get("/healthz").status_code == 200
    assert client.get("/readyz").status_code in (200, 503)  # open: its dependencies are down here, not the auth


def test_a_task_is_visible_only_to_the_key_that_created_it(client: TestClient, redis: fakeredis.FakeRedis) -> None:
    r = client.post("/v1/tasks", json=BODY, headers=_auth(K1))
    assert r.status_code == 202, r.text
    task_id = r.json()["task_id"]
    task = client.get(f"/v1/tasks/{task_id}", headers=_auth(K1)).json()
    assert task["owner"] == key_id(key_digest(K1)) and len(task["owner"]) == 16
    missing = client.get("/v1/tasks/no-such-task", headers=_auth(K2))
    for method, path in (
        ("GET", f"/v1/tasks/{task_id}"),
        ("GET", f"/v1/tasks/{task_id}/jobs"),
        ("GET", f"/v1/tasks/{task_id}/events"),
        ("POST", f"/v1/tasks/{task_id}/cancel"),
    ):
        r = client.request(method, path, headers=_auth(K2))
        assert r.status_code == 404, (path, r.text)
        # the same answer as for a task that does not exist: its existence is not revealed
        assert r.json()["detail"].replace(task_id, "X") == missing.json()["detail"].replace("no-such-task", "X")
    assert client.get(f"/v1/tasks/{task_id}/jobs", headers=_auth(K1)).status_code == 200
    assert client.get(f"/v1/tasks/{task_id}", headers=_auth(K1)).json()["status"] == "queued"  # k2 cancelled nothing
    # records name the key's id, never the key
    for key in redis.scan_iter("*"):
        assert K1.encode() not in key
        if redis.type(key) == b"string":
            assert K1.encode() not in redis.get(key)


def test_idempotency_keys_are_per_api_key(client: TestClient) -> None:
    headers = {"Idempotency-Key": "same-key"}
    first = client.post("/v1/tasks", json=BODY, headers=headers | _auth(K1)).json()["task_id"]
    replay = client.post("/v1/tasks", json=BODY, headers=headers | _auth(K1))
    assert replay.json()["task_id"] == first and replay.headers["Idempotent-Replayed"] == "true"
    other = client.post("/v1/tasks", json=BODY, headers=headers | _auth(K2))
    assert other.status_code == 202 and other.json()["task_id"] != first
    assert "Idempotent-Replayed" not in other.headers


def test_without_keys_the_loopback_gateway_is_open(redis: fakeredis.FakeRedis) -> None:
    with TestClient(_app(redis)) as c:
        r = c.post("/v1/tasks", json=BODY)
        assert r.status_code == 202
        assert c.get(f"/v1/tasks/{r.json()['task_id']}").json()["owner"] is None
        assert c.get("/v1/benchmarks").status_code == 200


@pytest.mark.parametrize("host", ["0.0.0.0", "::", "192.168.1.20", "gateway"])
def test_without_keys_the_gateway_refuses_to_listen_beyond_loopback(redis: fakeredis.FakeRedis, host: str) -> None:
    with pytest.raises(ExposureError, match="set GATEWAY_API_KEYS"):
        _app(redis, host=host)
    _app(redis, host=host, api_keys=K1)  # with a key it may


def test_hashed_key_file(tmp_path: Any, redis: fakeredis.FakeRedis) -> None:
    key, line = new_api_key()
    path = tmp_path / "keys"
    path.write_text(f"# lab keys\n{line}  # robot-lab\n\n{key_digest(K2)}\n")
    assert key not in path.read_text()
    with TestClient(_app(redis, api_keys_file=str(path))) as c:
        assert c.get("/v1/benchmarks", headers=_auth(key)).status_code == 200
        assert c.get("/v1/benchmarks", headers=_auth(K2)).status_code == 200
        assert c.get("/v1/benchmarks", headers=_auth(K1)).status_code == 401
    with pytest.raises(KeyFileError, match="line 2") as info:
        parse_key_file("sha256:" + "0" * 64 + "\nmy-plaintext-key\n")
    assert "my-plaintext-key" not in str(info.value)  # a misplaced key is not echoed


def test_keyring_identifies_only_its_keys() -> None:
    ring = Keyring.from_keys([K1, " ", K2])
    assert len(ring) == 2 and ring.enabled
    assert ring.identify(K1) == key_id(key_digest(K1)) != ring.identify(K2)
    assert ring.identify(K1[:-1]) is None and ring.identify("") is None and ring.identify(None) is None
    assert ring.identify_header(f"Bearer {K2}") == ring.identify(K2)
    assert ring.identify_header(f"bearer   {K2}") == ring.identify(K2)
    assert ring.identify_header(K2) is None
    assert not Keyring([]).enabled
