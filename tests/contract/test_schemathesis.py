"""Property-based contract tests: schemathesis drives each app from its own OpenAPI document.

Checks: no 5xx, status codes and content types the spec documents, bodies that conform to the
response schemas. (Schemathesis's "positive data acceptance" check is left out on purpose: the
services answer 422 for schema-valid but meaningless requests, such as a scene whose object sits
off the table, and say why.)
"""

from __future__ import annotations

import fakeredis
import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)
from schemathesis.checks import not_a_server_error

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
    from adaptpnp.clients import Clients
    from services.gateway.app import create_app
    from services.gateway.queue import InlineQueue
    from services.gateway.settings import GatewaySettings

    # downstream services are absent (port 9 refuses): readiness must say 503, nothing may 500
    clients = Clients.from_urls("http://127.0.0.1:9", "http://127.0.0.1:9", "http://127.0.0.1:9")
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
