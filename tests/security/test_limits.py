"""Per-key limits of POST /v1/tasks: a rate per minute and a bound on unfinished tasks, both 429 with Retry-After."""

from __future__ import annotations

from typing import Any

import fakeredis
from fastapi.testclient import TestClient

from services.common.clients import Clients
from services.gateway.app import create_app
from services.gateway.auth import LimitExceededError, TaskQuota
from services.gateway.queue import InlineQueue
from services.gateway.settings import GatewaySettings

K1 = "k1-0f1e2d3c4b5a69788796a5b4c3d2e1f0"
K2 = "k2-00112233445566778899aabbccddeeff"
BODY = {"instruction": "Move the box to the target pose.", "scene": {"benchmark": "box", "seed": 0}}


def _client(**settings: Any) -> TestClient:
    s = GatewaySettings(key_prefix="lim", api_keys=f"{K1},{K2}", **settings)
    clients = Clients.from_urls("http://planner.invalid", "http://twin.invalid", "http://executor.invalid")
    return TestClient(create_app(s, redis=fakeredis.FakeRedis(), queue=InlineQueue(), clients=clients))


def _post(c: TestClient, key: str, body: dict[str, Any] = BODY) -> Any:
    return c.post("/v1/tasks", json=body, headers={"Authorization": f"Bearer {key}"})


def test_rate_limit_per_key_answers_429_with_retry_after() -> None:
    with _client(rate_limit_per_min=3, max_active_tasks=0) as c:
        assert [_post(c, K1).status_code for _ in range(3)] == [202, 202, 202]
        r = _post(c, K1)
        assert r.status_code == 429 and r.json()["code"] == "rate_limited"
        assert 1 <= int(r.headers["Retry-After"]) <= 60
        assert "GATEWAY_RATE_LIMIT_PER_MIN" in r.json()["detail"]
        assert _post(c, K2).status_code == 202  # the other key has its own budget


def test_concurrent_task_bound_frees_a_slot_when_a_task_finishes() -> None:
    with _client(rate_limit_per_min=0, max_active_tasks=2) as c:
        ids = [_post(c, K1).json()["task_id"] for _ in range(2)]
        r = _post(c, K1)
        assert r.status_code == 429 and int(r.headers["Retry-After"]) >= 1
        assert "GATEWAY_MAX_ACTIVE_TASKS=2" in r.json()["detail"]
        assert _post(c, K2).status_code == 202
        cancel = c.post(f"/v1/tasks/{ids[0]}/cancel", headers={"Authorization": f"Bearer {K1}"})
        assert cancel.status_code == 200
        assert _post(c, K1).status_code == 202  # the cancelled task no longer counts
        assert _post(c, K1).status_code == 429


def test_a_refused_request_writes_no_task() -> None:
    with _client(rate_limit_per_min=1, max_active_tasks=0) as c:
        assert _post(c, K1).status_code == 202
        redis = c.app.state.store.r
        before = set(redis.scan_iter("lim:task:*"))
        assert len({k.split(b":")[2] for k in before}) == 1
        assert _post(c, K1).status_code == 429
        assert set(redis.scan_iter("lim:task:*")) == before


def test_rate_windows_are_per_minute() -> None:
    now = [120.5]
    quota = TaskQuota(fakeredis.FakeRedis(), "q", rate_per_min=2, max_active=0, clock=lambda: now[0])
    quota.check("a", lambda _: True)
    quota.check("a", lambda _: True)
    try:
        quota.check("a", lambda _: True)
        raise AssertionError("the third submission of the minute was accepted")
    except LimitExceededError as exc:
        assert exc.retry_after_s == 60  # ceil(180 - 120.5)
    now[0] = 180.0  # the next minute
    quota.check("a", lambda _: True)


def test_limits_do_not_apply_without_keys() -> None:
    s = GatewaySettings(key_prefix="lim", rate_limit_per_min=1, max_active_tasks=1)
    clients = Clients.from_urls("http://planner.invalid", "http://twin.invalid", "http://executor.invalid")
    with TestClient(create_app(s, redis=fakeredis.FakeRedis(), queue=InlineQueue(), clients=clients)) as c:
        assert [c.post("/v1/tasks", json=BODY).status_code for _ in range(3)] == [202, 202, 202]
