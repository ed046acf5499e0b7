"""What every HTTP service shares: error handling, body limits, operation ids, health answers.

Routes stay thin: they parse contracts, call domain code and map :class:`ServiceError` to a
``Problem`` body. No route ever answers a bare 500 traceback.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from typing import Annotated, Any

from fastapi import Depends, FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from fastapi.routing import APIRoute
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from adaptpnp.contracts.common import ErrorCode, Problem
from services.common.auth import INTERNAL_TOKEN_ENV, OPEN_PATHS, check_exposure, token_matches
from services.common.auth import internal_token as env_internal_token
from services.common.limits import DEFAULT_MAX_BODY_BYTES
from services.common.logging import ContextMiddleware
from services.common.metrics import RequestMetrics, metrics_response

log = logging.getLogger("services.common.http")


class ServiceError(Exception):
    """A failure with an HTTP status, a closed-set code and a message that says what to do."""

    def __init__(self, status: int, code: ErrorCode, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.code = code
        self.message = message


def _operation_id(route: APIRoute) -> str:
    """Stable operation ids: the route function's name."""
    return route.name


PROBLEM_RESPONSES: dict[int | str, dict[str, Any]] = {
    400: {"model": Problem, "description": "The request could not be processed as sent."},
    404: {"model": Problem, "description": "No such resource."},
    413: {"model": Problem, "description": "The body is larger than the service accepts."},
    422: {"model": Problem, "description": "The body or parameters failed validation; `errors` says where."},
    500: {"model": Problem, "description": "An internal error; the message says what failed."},
}


def _problem(status: int, detail: str, code: ErrorCode, errors: list[dict[str, Any]] | None = None) -> JSONResponse:
    body = Problem(detail=detail, code=code, errors=errors or [])
    return JSONResponse(status_code=status, content=body.model_dump(mode="json"))


def _json_safe_errors(errors: Any) -> list[dict[str, Any]]:
    out = []
    for err in errors:
        item = {k: v for k, v in dict(err).items() if k in ("loc", "msg", "type")}
        item["loc"] = [str(p) for p in item.get("loc", [])]
        out.append(item)
    return out


_internal_bearer = HTTPBearer(
    auto_error=False,
    scheme_name="InternalToken",
    description="The stack's service-to-service token (ADAPTPNP_INTERNAL_TOKEN), required when it is set.",
)

#: Default of :func:`create_service_app`'s ``internal_token``: read ``ADAPTPNP_INTERNAL_TOKEN``.
TOKEN_FROM_ENV = "env"


def require_internal_token(
    request: Request, credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_internal_bearer)]
) -> None:
    """Route dependency: 401 unless the request carries the app's internal token (open when it has none)."""
    expected = getattr(request.app.state, "internal_token", None)
    if expected is None or request.url.path in OPEN_PATHS:
        return
    if credentials is None or not token_matches(expected, credentials.credentials):
        raise HTTPException(
            401,
            "missing or wrong internal token: send Authorization: Bearer <ADAPTPNP_INTERNAL_TOKEN>",
            headers={"WWW-Authenticate": 'Bearer realm="adaptpnp-internal"'},
        )


#: App-wide dependency of the planner, twin and executor (the probes of ``OPEN_PATHS`` pass without a token).
INTERNAL_AUTH = [Depends(require_internal_token)]

UNAUTHORIZED_RESPONSE: dict[str, Any] = {
    "description": "No valid credentials: the `Authorization: Bearer` header is missing or wrong (header "
    "`WWW-Authenticate` says which scheme).",
    "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Problem"}}},
}


def _document_security(app: FastAPI) -> None:
    """Make ``app.openapi()`` say the truth: open probes need no credentials; secured operations may answer 401."""
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        first = app.openapi_schema is None
        schema = generate()
        if first:
            for path, operations in schema.get("paths", {}).items():
                for operation in operations.values():
                    if path in OPEN_PATHS:
                        operation.pop("security", None)
                    elif operation.get("security"):
                        operation.setdefault("responses", {}).setdefault("401", UNAUTHORIZED_RESPONSE)
        return schema

    app.openapi = openapi  # type: ignore[method-assign]


class BodySizeLimit:
    """Pure ASGI middleware answering 413 when a request body exceeds ``max_bytes``.

    Checks ``Content-Length`` up front; a streamed (chunked) body without one is read whole (up to the
    limit) before the app runs, so an oversize one is answered 413 and never reaches body parsing.
    """

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = -1
                if declared > self.max_bytes or declared < 0:
                    await self._reject(send)
                    return
        if any(name == b"transfer-encoding" for name, _ in scope.get("headers", [])):
            await self._buffered(scope, receive, send)
            return
        seen = 0

        async def limited_receive() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:  # more bytes than Content-Length declared
                    raise _BodyTooLargeError
            return message

        try:
            await self.app(scope, limited_receive, send)
        except _BodyTooLargeError:
            await self._reject(send)

    async def _buffered(self, scope: Scope, receive: Receive, send: Send) -> None:
        """A streamed (chunked) body: read it whole first, so an oversize one is a 413 before the app sees it
        (an error raised inside the app's body parsing would surface as a 400)."""
        chunks: list[bytes] = []
        seen = 0
        first: Message | None = None
        while True:
            message = await receive()
            if message["type"] != "http.request":
                first = message  # the client left: let the app see the disconnect
                break
            chunks.append(message.get("body", b""))
            seen += len(chunks[-1])
            if seen > self.max_bytes:
                await self._reject(send)
                return
            if not message.get("more_body", False):
                first = {"type": "http.request", "body": b"".join(chunks), "more_body": False}
                break
        replay = [first]

        async def replaying_receive() -> Message:
            return replay.pop() if replay else await receive()

        await self.app(scope, replaying_receive, send)

    async def _reject(self, send: Send) -> None:
        response = _problem(
            413,
            f"request body exceeds {self.max_bytes} bytes; send a smaller body",
            ErrorCode.invalid_request,
        )
        await send({"type": "http.response.start", "status": 413, "headers": [(b"content-type", b"application/json")]})
        await send({"type": "http.response.body", "body": response.body})


class _BodyTooLargeError(Exception):
    pass


def create_service_app(
    *,
    title: str,
    description: str,
    version: str = "0.1.0",
    max_body_bytes: int = DEFAULT_MAX_BODY_BYTES,
    lifespan: Callable[[FastAPI], Any] | None = None,
    service: str | None = None,
    internal_token: str | None = TOKEN_FROM_ENV,
) -> FastAPI:
    """A FastAPI app with the project's error model, body limit and stable operation ids.

    Also ``GET /metrics`` (Prometheus text format, not in the OpenAPI document), request counts and latencies
    per route labelled ``service`` (default: the title's last word, lower case), and the task context ids of
    the ``X-AdaptPNP-*`` headers bound for each request's log lines (:mod:`services.common.logging`).
    ``internal_token`` (default: ``ADAPTPNP_INTERNAL_TOKEN``, checked only when set) is required as a bearer
    token by every route but the probes (``OPEN_PATHS``); ``None`` installs no check (the gateway, which has
    its own API keys). It is kept on ``app.state.internal_token``.
    """
    app = FastAPI(
        title=title,
        description=description,
        version=version,
        generate_unique_id_function=_operation_id,
        responses=PROBLEM_RESPONSES,
        lifespan=lifespan,
        dependencies=INTERNAL_AUTH if internal_token is not None else None,
    )
    _document_security(app)

    @app.exception_handler(ServiceError)
    async def _service_error(_: Request, exc: ServiceError) -> JSONResponse:
        return _problem(exc.status, exc.message, exc.code)

    @app.exception_handler(RequestValidationError)
    async def _validation_error(_: Request, exc: RequestValidationError) -> JSONResponse:
        errors = _json_safe_errors(exc.errors())
        first = errors[0] if errors else {"loc": [], "msg": "invalid request"}
        where = ".".join(p for p in first["loc"] if p != "body") or "body"
        return _problem(422, f"invalid request at {where}: {first['msg']}", ErrorCode.invalid_request, errors)

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(_: Request, exc: StarletteHTTPException) -> JSONResponse:
        code = ErrorCode.invalid_request if exc.status_code < 500 else ErrorCode.internal_error
        code = {401: ErrorCode.unauthorized, 429: ErrorCode.rate_limited}.get(exc.status_code, code)
        response = _problem(exc.status_code, str(exc.detail), code)
        for name, value in (exc.headers or {}).items():  # e.g. Allow on a 405
            response.headers[name] = value
        return response

    @app.exception_handler(Exception)
    async def _unexpected(_: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error")
        # the exception's text stays in the log: it may hold addresses or credentials (a Redis URL, say)
        return _problem(
            500, f"internal error ({type(exc).__name__}); the service's log has the details", ErrorCode.internal_error
        )

    @app.get("/metrics", include_in_schema=False)
    def metrics() -> Response:
        body, content_type = metrics_response()
        return Response(content=body, media_type=content_type)

    app.state.internal_token = env_internal_token() if internal_token == TOKEN_FROM_ENV else (internal_token or None)
    if internal_token is not None:  # an internal service: open only on loopback (its settings' HOST variable)
        name = service or title.split()[-1].lower()
        host = os.environ.get(f"{name.upper()}_HOST", "127.0.0.1")
        check_exposure(name, host, protected=app.state.internal_token is not None, variable=INTERNAL_TOKEN_ENV)
    app.add_middleware(BodySizeLimit, max_bytes=max_body_bytes)
    app.add_middleware(ContextMiddleware)
    app.add_middleware(RequestMetrics, service=service or title.split()[-1].lower())
    return app
