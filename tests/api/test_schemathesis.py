"""Property-based contract tests: schemathesis drives each app from its own OpenAPI document.

Checks: no 5xx, status codes and content types the spec documents, bodies that conform to the
response schemas. Every app runs secured (the gateway with API keys, the others with an internal
token) and is driven authenticated; the negative cases send no credentials or wrong ones to every
operation (401) and ask for another key's task on every task route (never answered).
(Schemathesis's "positive data acceptance" check is left out on purpose: the services answer 422
for schema-valid but meaningless requests, such as a scene whose object sits off the table, and
say why.)
"""

from __future__ import annotations

import fakeredis
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, Phase, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)

CHECKS = [
    not_a_server_error,
    status_code_conformance,
    content_type_conformance,
    response_schema_conformance,
    response_headers_conformance,
]
API_KEY = "schemathesis-key-6f1d2c3b4a59687766554433"
OTHER_KEY = "schemathesis-other-0a1b2c3d4e5f60718293a4b5"
TOKEN = "schemathesis-internal-9e8d7c6b5a4f3e2d1c0b"
KEY_AUTH = {"Authorization": f"Bearer {API_KEY}"}
TOKEN_AUTH = {"Authorization": f"Bearer {TOKEN}"}
OPEN_PATHS = {"/healthz", "/readyz"}

SETTINGS = settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    derandomize=True,
)


def _authenticated(case: schemathesis.Case, auth: dict[str, str]):
    """Call with real credentials, replacing any Authorization header schemathesis generated from the scheme."""
    case.headers = {k: v for k, v in (case.headers or {}).items() if k.lower() != "authorization"} | auth
    return case.call_and_validate(checks=CHECKS)


def _secured(app):
    app.state.internal_token = TOKEN  # what ADAPTPNP_INTERNAL_TOKEN would set, without touching the environment
    return app


def _planner_app():
    from services.planner.app import create_app

    return _secured(create_app())


def _gateway_app():
    from services.common.clients import Clients
    from services.common.transport import InProcessTransport
    from services.gateway.app import create_app
    from services.gateway.queue import InlineQueue
    from services.gateway.settings import GatewaySettings

    # the real planner, twin and executor apps behind in-process transports, so /readyz is green;
    # queued jobs are never drained here: the contract, not the episode, is under test
    transports = {
        "planner": InProcessTransport(_planner_app()).start(),
        "twin": InProcessTransport(_twin_app()).start(),
        "executor": InProcessTransport(_executor_app()).start(),
    }
    clients = Clients.from_urls("http://planner", "http://twin", "http://executor", transports=transports, token=TOKEN)
    settings = GatewaySettings(
        key_prefix="schemathesis", api_keys=f"{API_KEY},{OTHER_KEY}", rate_limit_per_min=0, max_active_tasks=0
    )
    return create_app(settings, redis=fakeredis.FakeRedis(), queue=InlineQueue(), clients=clients)


def _twin_app():
    from services.twin.app import create_app
    from services.twin.settings import TwinSettings

    return _secured(create_app(TwinSettings(mode="inline")))


def _executor_app():
    from services.executor.app import create_app

    return _secured(create_app())


planner_schema = schemathesis.openapi.from_asgi("/openapi.json", _planner_app())


@planner_schema.parametrize()
@SETTINGS
def test_planner_conforms(case: schemathesis.Case) -> None:
    assert _authenticated(case, TOKEN_AUTH).status_code != 401


gateway_app = _gateway_app()
gateway_schema = schemathesis.openapi.from_asgi("/openapi.json", gateway_app)
twin_schema = schemathesis.openapi.from_asgi("/openapi.json", _twin_app())
executor_schema = schemathesis.openapi.from_asgi("/openapi.json", _executor_app())


@gateway_schema.parametrize()
@SETTINGS
def test_gateway_conforms(case: schemathesis.Case) -> None:
    assert _authenticated(case, KEY_AUTH).status_code != 401


@twin_schema.parametrize()
@settings(SETTINGS, max_examples=12)
def test_twin_conforms(case: schemathesis.Case) -> None:
    assert _authenticated(case, TOKEN_AUTH).status_code != 401


@executor_schema.parametrize()
@settings(SETTINGS, max_examples=15)
def test_executor_conforms(case: schemathesis.Case) -> None:
    assert _authenticated(case, TOKEN_AUTH).status_code != 401


def _refused_without_credentials(case: schemathesis.Case, wrong: str) -> None:
    """No credentials, a wrong bearer and a non-bearer header: 401 with a Problem and WWW-Authenticate."""
    if case.operation.path in OPEN_PATHS:
        assert case.call().status_code in (200, 503)  # the probes stay open
        return
    generated = {k: v for k, v in (case.headers or {}).items() if k.lower() != "authorization"}
    if case.body is not None:  # a JSON body: an unparsable one is refused (400) before any route code runs
        case.body, case.media_type = {}, "application/json"
    for auth in ({}, {"Authorization": f"Bearer {wrong}"}, {"Authorization": f"Basic {wrong}"}):
        case.headers = generated | auth
        response = case.call()
        assert response.status_code == 401, (case.operation.path, auth, response.text)
        headers = {k.lower(): v for k, v in response.headers.items()}
        challenge = headers["www-authenticate"]
        assert (challenge[0] if isinstance(challenge, list) else challenge).startswith("Bearer")
        assert response.json()["code"] == "unauthorized"
        case.validate_response(response, checks=CHECKS)


# generated cases only: the explicit/coverage examples (other methods, every boundary) add minutes, not routes
NEGATIVE = settings(SETTINGS, max_examples=3, phases=[Phase.generate])


@gateway_schema.parametrize()
@NEGATIVE
def test_gateway_refuses_requests_without_a_valid_key(case: schemathesis.Case) -> None:
    _refused_without_credentials(case, wrong=TOKEN)  # the internal token is no API key


@planner_schema.parametrize()
@NEGATIVE
def test_planner_refuses_requests_without_the_token(case: schemathesis.Case) -> None:
    _refused_without_credentials(case, wrong=API_KEY)


@twin_schema.parametrize()
@NEGATIVE
def test_twin_refuses_requests_without_the_token(case: schemathesis.Case) -> None:
    _refused_without_credentials(case, wrong=API_KEY)


@executor_schema.parametrize()
@NEGATIVE
def test_executor_refuses_requests_without_the_token(case: schemathesis.Case) -> None:
    _refused_without_credentials(case, wrong=API_KEY)


with TestClient(gateway_app) as _c:
    OTHER_TASK = _c.post(
        "/v1/tasks",
        json={"instruction": "Move the box.", "scene": {"benchmark": "box", "seed": 0}},
        headers={"Authorization": f"Bearer {OTHER_KEY}"},
    ).json()["task_id"]


@gateway_schema.parametrize()
@NEGATIVE
def test_gateway_never_answers_another_keys_task(case: schemathesis.Case) -> None:
    if "{task_id}" not in case.operation.path:
        return
    case.path_parameters = {**(case.path_parameters or {}), "task_id": OTHER_TASK}
    response = case.call(headers=KEY_AUTH)
    # 404 as for a task that does not exist (or 422 when another generated parameter is invalid)
    assert response.status_code in (404, 422), (case.operation.path, response.status_code, response.text)
    case.validate_response(response, checks=CHECKS)
