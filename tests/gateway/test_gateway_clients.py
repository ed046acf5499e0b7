"""Typed clients: contracts in and out, Problem bodies and connection failures as ServiceCallError."""

from __future__ import annotations

import socket

import httpx
import pytest
from gateway_fakes import ScriptedExecutorClient, make_scene

from adaptpnp.contracts import ErrorCode, PlanStep, StepRequest
from services.common.clients import ExecutorClient, PlannerClient, ServiceCallError, TwinClient


def test_client_sends_the_contract_and_parses_the_answer() -> None:
    seen: dict = {}
    fake = ScriptedExecutorClient(make_scene())
    expected = fake.step("ep", StepRequest(step_id="s1", step=PlanStep(primitive="release")))

    def handler(request: httpx.Request) -> httpx.Response:
        seen["method"], seen["url"], seen["body"] = request.method, str(request.url), request.content
        seen["timeout"] = request.extensions["timeout"]
        return httpx.Response(200, content=expected.model_dump_json())

    client = ExecutorClient("http://executor:8003/", transport=httpx.MockTransport(handler))
    feedback = client.step("ep", StepRequest(step_id="s1", step=PlanStep(primitive="release")))
    assert feedback == expected
    assert seen["method"] == "POST" and seen["url"] == "http://executor:8003/v1/episodes/ep/steps"
    assert StepRequest.model_validate_json(seen["body"]).step_id == "s1"
    assert seen["timeout"]["read"] == ExecutorClient.default_timeout_s and seen["timeout"]["connect"] == 5.0


def test_observation_passes_the_depth_flag() -> None:
    urls = []

    def handler(request: httpx.Request) -> httpx.Response:
        urls.append(str(request.url))
        return httpx.Response(200, content=ScriptedExecutorClient(make_scene()).observation("ep").model_dump_json())

    client = ExecutorClient("http://e", transport=httpx.MockTransport(handler))
    client.observation("ep", depth=True)
    assert urls == ["http://e/v1/episodes/ep/observation?depth=true"]


def test_problem_answer_raises_with_its_error_info() -> None:
    def handler(request: httpx.Request) -> httpx.Response:
        return httpx.Response(422, json={"detail": "step 0 names unknown object 'ghost'", "code": "invalid_plan"})

    client = PlannerClient("http://planner", transport=httpx.MockTransport(handler))
    with pytest.raises(ServiceCallError) as info:
        client.healthz()
    assert info.value.status == 422
    assert info.value.error.code is ErrorCode.invalid_plan
    assert info.value.error.message == "step 0 names unknown object 'ghost'"
    assert info.value.service == "planner" and info.value.url == "http://planner/healthz"


def test_non_problem_error_body_is_still_a_clear_error() -> None:
    client = TwinClient("http://twin", transport=httpx.MockTransport(lambda r: httpx.Response(502, text="bad gateway")))
    with pytest.raises(ServiceCallError) as info:
        client.healthz()
    assert info.value.status == 502 and info.value.error.code is ErrorCode.internal_error
    assert "twin answered 502" in info.value.error.message and "11 bytes, text/plain" in info.value.error.message
    assert "bad gateway" not in info.value.error.message  # upstream bodies are summarised, never echoed


def test_invalid_success_body_is_an_error_not_a_crash() -> None:
    client = TwinClient("http://twin", transport=httpx.MockTransport(lambda r: httpx.Response(200, json={"x": 1})))
    with pytest.raises(ServiceCallError) as info:
        client.healthz()
    assert info.value.error.code is ErrorCode.internal_error and "not a valid Health" in info.value.error.message


def test_readyz_returns_the_503_health_body() -> None:
    def handler(request: httpx.Request) -> httpx.Response:
        return httpx.Response(503, json={"status": "unavailable", "checks": {"redis": "down"}})

    health = TwinClient("http://twin", transport=httpx.MockTransport(handler)).readyz()
    assert health.status == "unavailable" and health.checks == {"redis": "down"}


def test_connection_refused_is_service_unavailable_naming_the_service_not_its_url() -> None:
    with socket.socket() as sock:  # a port nobody listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    with ExecutorClient(f"http://127.0.0.1:{port}") as client, pytest.raises(ServiceCallError) as info:
        client.get_episode("ep")
    assert info.value.error.code is ErrorCode.service_unavailable
    assert info.value.status == 503
    message = info.value.error.message
    assert "executor" in message and str(port) not in message  # the dependency is named, its address is not
    assert info.value.url == f"http://127.0.0.1:{port}/v1/episodes/ep"  # kept for the logs


def test_read_timeout_is_a_timeout_error() -> None:
    def handler(request: httpx.Request) -> httpx.Response:
        raise httpx.ReadTimeout("slow", request=request)

    client = PlannerClient("http://planner", transport=httpx.MockTransport(handler))
    with pytest.raises(ServiceCallError) as info:
        client.healthz()
    assert info.value.error.code is ErrorCode.timeout and "did not answer in time" in info.value.error.message


def test_shared_client_is_not_closed_by_the_wrapper() -> None:
    shared = httpx.Client(transport=httpx.MockTransport(lambda r: httpx.Response(200, json={"status": "ok"})))
    with PlannerClient("http://p", client=shared) as client:
        assert client.healthz().status == "ok"
    assert not shared.is_closed
    with pytest.raises(ValueError, match="either client or transport"):
        PlannerClient("http://p", client=shared, transport=httpx.MockTransport(lambda r: httpx.Response(200)))
