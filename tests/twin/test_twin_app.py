"""The twin's HTTP routes: contract in, contract out, clear Problem answers."""

from __future__ import annotations

import time

import pytest
from fastapi.testclient import TestClient
from twin_factories import edge_scene, push_request

from adaptpnp.contracts import Health, PlanStep, Problem, SampleRequest, SampleResult
from services.twin.app import create_app
from services.twin.pipeline import InlineRunner
from services.twin.settings import TwinSettings
from services.twin.types import ChunkResult
from tests.helpers import free_port


class CountingRunner(InlineRunner):
    """An inline runner that records how many chunks it ran."""

    def __init__(self) -> None:
        super().__init__()
        self.chunks = 0

    def run(self, request: SampleRequest, chunks: list[list[int]]) -> list[ChunkResult]:
        self.chunks += len(chunks)
        return super().run(request, chunks)


@pytest.fixture(scope="module")
def client() -> TestClient:
    return TestClient(create_app(TwinSettings(mode="inline")))


def _body(**overrides) -> dict:
    return push_request(**overrides).model_dump(mode="json")


def test_health_and_readiness_inline(client: TestClient) -> None:
    for path in ("/healthz", "/readyz"):
        r = client.get(path)
        assert r.status_code == 200
        assert Health.model_validate(r.json()).status == "ok"


def test_sample_returns_ranked_rendered_candidates(client: TestClient) -> None:
    r = client.post("/v1/sample", json=_body(render=True, n_candidates=32, chunk_size=8))
    assert r.status_code == 200, r.text
    result = SampleResult.model_validate(r.json())
    assert result.n_sampled == 32 and result.chunks == 4
    assert len(result.candidates) == 4
    assert all(c.image is not None and c.image.width == 640 for c in result.candidates)
    assert [c.index for c in result.candidates] == [0, 1, 2, 3]


def test_injected_runner_is_used() -> None:
    runner = CountingRunner()
    client = TestClient(create_app(TwinSettings(), runner=runner))
    r = client.post("/v1/sample", json=_body(n_candidates=20, chunk_size=5))
    assert r.status_code == 200
    assert runner.chunks == 4


@pytest.mark.parametrize(
    ("overrides", "code", "needle"),
    [
        ({"step": PlanStep(primitive="push", object="ghost")}, "invalid_request", "unknown object 'ghost'"),
        ({"anchor": (3.0, 0.0, 0.0)}, "invalid_request", "not above the support surface"),
        ({"step": PlanStep(primitive="grasp", object="box")}, "invalid_request", "'grasp'"),
    ],
)
def test_bad_requests_get_a_problem(client: TestClient, overrides: dict, code: str, needle: str) -> None:
    r = client.post("/v1/sample", json=_body(**overrides))
    assert r.status_code == 422
    problem = Problem.model_validate(r.json())
    assert problem.code.value == code
    assert needle in problem.detail


def test_no_feasible_subgoal_is_a_problem_with_counts(client: TestClient) -> None:
    # the anchor at the movable pole: every candidate placed there overlaps it (an overlapped fixture is
    # climbed instead: candidates are lifted clear of it and settle on it)
    body = _body(spec=edge_scene(), anchor=(0.30, 0.40, 0.0), position_radius_m=0.01, n_candidates=4)
    r = client.post("/v1/sample", json=body)
    assert r.status_code == 422
    problem = Problem.model_validate(r.json())
    assert problem.code.value == "no_feasible_subgoal"
    assert "interpenetrating: 4" in problem.detail


def test_malformed_body_is_rejected_with_the_field(client: TestClient) -> None:
    body = _body()
    body["n_candidates"] = 0
    r = client.post("/v1/sample", json=body)
    assert r.status_code == 422
    assert "n_candidates" in r.json()["detail"]
    body = _body()
    body["scene"]["objects"][0]["pose"]["orientation"] = [0, 0, 0, 0]
    assert client.post("/v1/sample", json=body).status_code == 422


def test_celery_mode_without_redis_is_not_ready_and_sampling_fails_clearly() -> None:
    url = f"redis://127.0.0.1:{free_port()}/0"  # nothing listens there
    settings = TwinSettings(mode="celery", redis_url=url, key_prefix="twin-test-noredis", readiness_timeout_s=0.5)
    client = TestClient(create_app(settings))
    t0 = time.monotonic()
    r = client.get("/readyz")
    assert r.status_code == 503
    health = Health.model_validate(r.json())
    assert health.status == "unavailable"
    assert "unreachable" in health.checks["redis"]
    r = client.post("/v1/sample", json=_body(n_candidates=4))
    assert r.status_code == 503, r.text
    problem = Problem.model_validate(r.json())
    assert problem.code.value == "service_unavailable"
    assert "cannot queue twin chunk tasks" in problem.detail
    assert time.monotonic() - t0 < 30
    assert client.get("/healthz").status_code == 200
