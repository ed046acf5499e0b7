"""The same store and loop on a real Redis server (skipped when none answers at 127.0.0.1:6379).

Uses database 15 and a unique key prefix, and deletes only its own keys afterwards.
"""

from __future__ import annotations

import uuid

import pytest
import redis
from gateway_fakes import ScriptedExecutorClient, ScriptedPlannerClient, ScriptedTwinClient, make_scene

from adaptpnp.contracts import ErrorCode, Status
from services.common.clients import Clients
from services.gateway.app import create_app
from services.gateway.queue import InlineQueue
from services.gateway.settings import GatewaySettings

REDIS_URL = "redis://127.0.0.1:6379/15"


@pytest.fixture
def real_redis():
    client = redis.Redis.from_url(REDIS_URL, socket_connect_timeout=0.5)
    try:
        client.ping()
    except redis.RedisError:
        pytest.skip("no Redis server at 127.0.0.1:6379")
    prefix = f"test-gateway-{uuid.uuid4().hex[:12]}"
    yield client, prefix
    for key in client.scan_iter(f"{prefix}:*"):
        client.delete(key)
    client.close()


def test_episode_with_a_replan_on_real_redis(real_redis, tmp_path) -> None:
    from fastapi.testclient import TestClient

    client, prefix = real_redis
    scene = make_scene()
    executor = ScriptedExecutorClient(scene, [ErrorCode.slipped])
    clients = Clients(planner=ScriptedPlannerClient(), twin=ScriptedTwinClient(), executor=executor)  # type: ignore[arg-type]
    queue = InlineQueue()
    settings = GatewaySettings(key_prefix=prefix, artifact_dir=str(tmp_path))
    app = create_app(settings, redis=client, queue=queue, clients=clients)
    with TestClient(app) as http:
        body = {"instruction": "align the box", "scene": {"spec": scene.model_dump(mode="json")}}
        first = http.post("/v1/tasks", json=body, headers={"Idempotency-Key": prefix})
        again = http.post("/v1/tasks", json=body, headers={"Idempotency-Key": prefix})
        assert first.json() == again.json()
        task_id = first.json()["task_id"]
        queue.drain()
        task = http.get(f"/v1/tasks/{task_id}").json()
        assert task["status"] == Status.succeeded and task["result"]["replans"] == 1
        jobs = http.get(f"/v1/tasks/{task_id}/jobs").json()["jobs"]
        assert [j["kind"] for j in jobs].count("plan") == 2
        events = http.get(f"/v1/tasks/{task_id}/events").text
        assert events.count("event: job.queued") == len(jobs) and events.rstrip().endswith("}")
        assert "event: task.succeeded" in events
    assert all(k.decode().startswith(prefix) for k in client.scan_iter(f"{prefix}:*"))
