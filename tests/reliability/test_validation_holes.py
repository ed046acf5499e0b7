"""Bad input that used to get through: negative or coerced seeds, oversize chunked bodies (each a 4xx that says why)."""

from __future__ import annotations

import fakeredis
import pytest
from fastapi.testclient import TestClient

from services.executor.app import create_app as executor_app
from services.executor.settings import ExecutorSettings
from services.gateway.app import create_app as gateway_app
from services.gateway.queue import InlineQueue
from services.gateway.settings import GatewaySettings
from tests.executor.executor_scenes import box_scene


@pytest.fixture(scope="module")
def gateway() -> TestClient:
    app = gateway_app(
        GatewaySettings(max_body_bytes=4096), redis=fakeredis.FakeRedis(), queue=InlineQueue(), clients=object()
    )  # type: ignore[arg-type]
    return TestClient(app)


def test_executor_answers_422_not_500_to_a_negative_seed() -> None:
    with TestClient(executor_app(ExecutorSettings(max_episodes=1))) as client:
        body = {"episode_id": "e", "scene": box_scene(0).model_dump(mode="json"), "seed": -1}
        response = client.post("/v1/episodes", json=body)
    assert response.status_code == 422, response.text
    assert "seed" in response.json()["detail"]


@pytest.mark.parametrize("seed", ["7", False, True, 7.5])
def test_a_seed_that_is_not_an_integer_is_refused_not_coerced(gateway: TestClient, seed: object) -> None:
    response = gateway.post("/v1/tasks", json={"instruction": "push", "scene": {"benchmark": "box", "seed": seed}})
    assert response.status_code == 422, response.text
    assert "seed" in response.json()["detail"] and "integer" in response.json()["detail"]
    response = gateway.post(
        "/v1/tasks", json={"instruction": "push", "scene": {"benchmark": "box"}, "options": {"seed": seed}}
    )
    assert response.status_code == 422, response.text


def test_a_chunked_body_over_the_limit_is_413(gateway: TestClient) -> None:
    def chunks():
        for _ in range(10):
            yield b"x" * 1000

    response = gateway.post("/v1/tasks", content=chunks(), headers={"content-type": "application/json"})
    assert response.status_code == 413, response.text
    assert "4096" in response.json()["detail"]


def test_a_small_chunked_body_still_reaches_validation(gateway: TestClient) -> None:
    def chunks():
        yield b'{"instruction": "push", '
        yield b'"scene": {"benchmark": "box", "seed": "7"}}'

    response = gateway.post("/v1/tasks", content=chunks(), headers={"content-type": "application/json"})
    assert response.status_code == 422, response.text
