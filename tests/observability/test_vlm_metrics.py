"""VLM metrics of the OpenAI-compatible backend against the local stand-in of the protocol (tests/planner's
fake server): calls by outcome, the tokens the answer's ``usage`` reports, and retries after a 429."""

from __future__ import annotations

from fastapi.testclient import TestClient
from prometheus_client import REGISTRY

from services.planner.app import create_app
from services.planner.backends.openai import OpenAIBackend
from services.planner.settings import PlannerSettings
from tests.planner.fake_openai import FakeOpenAI, completion, error, serve
from tests.planner.planner_factories import plan_request

PLAN = {"reasoning": "push it", "steps": [{"primitive": "push", "object": "box", "params": {"place": "target"}}]}


def value(name: str, **labels: str) -> float:
    return REGISTRY.get_sample_value(name, labels) or 0.0


def test_calls_tokens_and_retries_are_counted() -> None:
    fake = FakeOpenAI()
    with serve(fake) as url:
        settings = PlannerSettings(backend="openai", openai_base_url=url, openai_api_key="sk-test")
        backend = OpenAIBackend(settings, sleep=lambda _s: None, seed=1)
        client = TestClient(create_app(settings, backend=backend))
        ok = {"backend": "openai", "call": "plan", "outcome": "ok"}
        before = (
            value("adaptpnp_vlm_calls_total", **ok),
            value("adaptpnp_vlm_tokens_total", backend="openai", kind="prompt"),
            value("adaptpnp_vlm_tokens_total", backend="openai", kind="completion"),
            value("adaptpnp_vlm_retries_total", backend="openai"),
            value("adaptpnp_vlm_calls_total", backend="openai", call="plan", outcome="error"),
        )
        fake.queue(error(429, "slow down", "rate_limit_error", retry_after="0"), completion(PLAN))
        r = client.post("/v1/plan", json=plan_request().model_dump(mode="json"))
        assert r.status_code == 200, r.text
        fake.queue(*(error(500, "down") for _ in range(settings.max_retries + 1)))
        assert client.post("/v1/plan", json=plan_request().model_dump(mode="json")).status_code >= 500
        after = (
            value("adaptpnp_vlm_calls_total", **ok),
            value("adaptpnp_vlm_tokens_total", backend="openai", kind="prompt"),
            value("adaptpnp_vlm_tokens_total", backend="openai", kind="completion"),
            value("adaptpnp_vlm_retries_total", backend="openai"),
            value("adaptpnp_vlm_calls_total", backend="openai", call="plan", outcome="error"),
        )
    calls, prompt, completion_tokens, retries, errors = (a - b for a, b in zip(after, before, strict=True))
    assert calls == 1 and errors == 1
    assert (prompt, completion_tokens) == (100, 20)  # the stand-in's usage of its one good answer
    assert retries == 1 + settings.max_retries
