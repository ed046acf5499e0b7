"""Property-based contract tests: schemathesis drives each app from its own OpenAPI document.

Checks: no 5xx, status codes and content types the spec documents, bodies that conform to the
response schemas. (Schemathesis's "positive data acceptance" check is left out on purpose: the
services answer 422 for schema-valid but meaningless requests, such as a scene whose object sits
off the table, and say why.)
"""

from __future__ import annotations

import fakeredis
import schemathesis
from hypothesis import HealthCheck, settings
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
SETTINGS = settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    derandomize=True,
)


def _planner_app():
    from services.planner.app import create_app

    return create_app()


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
    clients = Clients.from_urls("http://planner", "http://twin", "http://executor", transports=transports)
    return create_app(
        GatewaySettings(key_prefix="schemathesis"), redis=fakeredis.FakeRedis(), queue=InlineQueue(), clients=clients
    )


def _twin_app():
    from services.twin.app import create_app
    from services.twin.settings import TwinSettings

    return create_app(TwinSettings(mode="inline"))


def _executor_app():
    from services.executor.app import create_app

    return create_app()


planner_schema = schemathesis.openapi.from_asgi("/openapi.json", _planner_app())


@planner_schema.parametrize()
@SETTINGS
def test_planner_conforms(case: schemathesis.Case) -> None:
    case.call_and_validate(checks=CHECKS)


gateway_schema = schemathesis.openapi.from_asgi("/openapi.json", _gateway_app())
twin_schema = schemathesis.openapi.from_asgi("/openapi.json", _twin_app())
executor_schema = schemathesis.openapi.from_asgi("/openapi.json", _executor_app())


@gateway_schema.parametrize()
@SETTINGS
def test_gateway_conforms(case: schemathesis.Case) -> None:
    case.call_and_validate(checks=CHECKS)


@twin_schema.parametrize()
@settings(SETTINGS, max_examples=12)
def test_twin_conforms(case: schemathesis.Case) -> None:
    case.call_and_validate(checks=CHECKS)


@executor_schema.parametrize()
@settings(SETTINGS, max_examples=15)
def test_executor_conforms(case: schemathesis.Case) -> None:
    case.call_and_validate(checks=CHECKS)
