"""The service-to-service token: planner, twin and executor answer 401 without it on every route but the probes,
the clients send it, `adaptpnp up` makes one, and an internal service refuses to listen beyond loopback without one."""

from __future__ import annotations

import re
from typing import Any

import httpx
import pytest
from fastapi.routing import APIRoute
from fastapi.testclient import TestClient

from adaptpnp_cli.cli import exposure_refusal
from adaptpnp_cli.supervisor import Stack, StackConfig
from services.common.auth import INTERNAL_TOKEN_ENV, OPEN_PATHS, ExposureError, is_loopback, token_matches
from services.common.clients import ExecutorClient, PlannerClient
from services.common.transport import InProcessTransport

TOKEN = "internal-7c1d0e5b2a9f4e3d8c6b"


def _planner() -> Any:
    from services.planner.app import create_app

    return create_app()


def _twin() -> Any:
    from services.twin.app import create_app
    from services.twin.settings import TwinSettings

    return create_app(TwinSettings(mode="inline"))


def _executor() -> Any:
    from services.executor.app import create_app

    return create_app()


FACTORIES = {"planner": _planner, "twin": _twin, "executor": _executor}


@pytest.fixture
def with_token(monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setenv(INTERNAL_TOKEN_ENV, TOKEN)
    return TOKEN


@pytest.mark.parametrize("service", sorted(FACTORIES))
def test_every_route_but_the_probes_needs_the_token(service: str, with_token: str) -> None:
    app = FACTORIES[service]()
    routes = [r for r in app.routes if isinstance(r, APIRoute) and r.path not in OPEN_PATHS]
    assert routes, "no secured route found"
    with TestClient(app) as c:
        for route in routes:
            path = re.sub(r"\{[^}]+\}", "ep-1", route.path)
            for method in sorted(route.methods):
                for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": TOKEN}):
                    r = c.request(method, path, headers=headers, json={} if method in ("POST", "PUT") else None)
                    assert r.status_code == 401, (service, method, path, headers, r.text)
                    assert r.headers["WWW-Authenticate"].startswith("Bearer")
                    assert r.json()["code"] == "unauthorized" and TOKEN not in r.text
                # with the token the request reaches the route (which then judges the body/id)
                r = c.request(
                    method, path, headers={"Authorization": f"Bearer {TOKEN}"}, json={} if method == "POST" else None
                )
                assert r.status_code != 401, (service, method, path)
        for probe in ("/healthz", "/readyz"):
            assert c.get(probe).status_code in (200, 503)
        spec = app.openapi()
        assert spec["components"]["securitySchemes"]["InternalToken"] == {
            "type": "http",
            "scheme": "bearer",
            "description": spec["components"]["securitySchemes"]["InternalToken"]["description"],
        }
        assert "security" not in spec["paths"]["/healthz"]["get"]


def test_the_clients_send_the_token(with_token: str) -> None:
    transport = InProcessTransport(_executor()).start()
    try:
        with ExecutorClient("http://executor", transport=transport) as client:
            assert client.healthz().status == "ok"
            with pytest.raises(Exception) as info:  # past the auth: the episode does not exist
                client.get_episode("nope")
            assert getattr(info.value, "status", None) == 404
        with ExecutorClient("http://executor", transport=transport, token="wrong") as client:
            with pytest.raises(Exception) as info:
                client.get_episode("nope")
            assert getattr(info.value, "status", None) == 401
    finally:
        transport.close()
    seen: list[httpx.Request] = []

    def record(request: httpx.Request) -> httpx.Response:
        seen.append(request)
        return httpx.Response(200, json={"status": "ok", "checks": {}})

    with PlannerClient("http://planner", transport=httpx.MockTransport(record)) as planner:
        planner.healthz()
    assert seen[0].headers["authorization"] == f"Bearer {TOKEN}"


def test_without_a_token_the_services_are_open_on_loopback(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(INTERNAL_TOKEN_ENV, raising=False)
    with TestClient(_executor()) as c:
        assert c.get("/v1/episodes/nope").status_code == 404


@pytest.mark.parametrize("service", sorted(FACTORIES))
def test_an_internal_service_refuses_to_listen_beyond_loopback_without_a_token(
    service: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv(INTERNAL_TOKEN_ENV, raising=False)
    monkeypatch.setenv(f"{service.upper()}_HOST", "0.0.0.0")
    with pytest.raises(ExposureError, match=INTERNAL_TOKEN_ENV):
        FACTORIES[service]()
    refusal = exposure_refusal(service, "0.0.0.0", None)
    assert refusal is not None and INTERNAL_TOKEN_ENV in refusal
    assert exposure_refusal(service, "127.0.0.1", None) is None
    monkeypatch.setenv(INTERNAL_TOKEN_ENV, TOKEN)
    assert exposure_refusal(service, "0.0.0.0", None) is None
    FACTORIES[service]()


def test_up_generates_one_token_for_all_its_processes(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(INTERNAL_TOKEN_ENV, raising=False)
    stack = Stack(StackConfig())
    first = stack.process_environment()[INTERNAL_TOKEN_ENV]
    assert len(first) >= 40 and stack.process_environment()[INTERNAL_TOKEN_ENV] == first
    assert Stack(StackConfig()).process_environment()[INTERNAL_TOKEN_ENV] != first  # random per stack
    monkeypatch.setenv(INTERNAL_TOKEN_ENV, TOKEN)
    assert Stack(StackConfig()).process_environment()[INTERNAL_TOKEN_ENV] == TOKEN


def test_up_refuses_a_public_host_without_api_keys(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("GATEWAY_API_KEYS", raising=False)
    monkeypatch.delenv("GATEWAY_API_KEYS_FILE", raising=False)
    refusal = Stack(StackConfig(host="0.0.0.0")).exposure_refusal()
    assert refusal is not None and "GATEWAY_API_KEYS" in refusal
    assert Stack(StackConfig(host="127.0.0.1")).exposure_refusal() is None
    assert Stack(StackConfig(host="0.0.0.0"), extra_env={"GATEWAY_API_KEYS": "k"}).exposure_refusal() is None


def test_loopback_and_token_comparison() -> None:
    assert all(is_loopback(h) for h in ("127.0.0.1", "127.8.0.1", "::1", "[::1]", "localhost"))
    assert not any(is_loopback(h) for h in ("0.0.0.0", "::", "10.0.0.2", "planner", ""))
    assert token_matches(TOKEN, TOKEN) and not token_matches(TOKEN, TOKEN[:-1]) and not token_matches(TOKEN, None)
