"""HTTP adapter of the planner: thin routes over a :class:`PlannerBackend`.

Run it with ``uvicorn --factory services.planner.app:create_app --port 8001``.
"""

from __future__ import annotations

import time
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from typing import Annotated, Any, TypeVar

from fastapi import Depends, FastAPI, Request

from adaptpnp.contracts import (
    ErrorCode,
    Health,
    PlanRequest,
    PlanResponse,
    Problem,
    ReflectRequest,
    ReflectResponse,
    SelectRequest,
    SelectResponse,
)
from adaptpnp.contracts.grounding import GroundRequest, GroundResponse
from adaptpnp.contracts.observation import view_of
from services.common.http import ServiceError, create_service_app
from services.common.metrics import VLM_CALLS
from services.planner.backends import PlannerBackend, PlannerError, make_backend
from services.planner.offline.grounding import offline_ground
from services.planner.settings import PlannerSettings

T = TypeVar("T")

BACKEND_ERRORS: dict[int | str, dict[str, Any]] = {
    502: {
        "model": Problem,
        "description": "The planner backend could not answer: the VLM's answer was still invalid after a re-ask "
        "(invalid_answer, reflectable), the endpoint is misconfigured (configuration_error: key, model or URL), "
        "failed or timed out (service_unavailable), or rejected the request (planner_error); the detail says what "
        "was wrong and which setting to fix.",
    },
}

DESCRIPTION = """\
Task planner, reflector and sub-goal selector of AdaptPNP.

- `POST /v1/plan`: a plan skeleton (primitives push, rotate, grasp, moveto, release with discrete parameters)
  for an instruction, an observation and the earlier attempts.
- `POST /v1/reflect`: why a step failed, and advice for the replan.
- `POST /v1/select`: which rendered sub-goal candidate to execute; `index` is always one of the candidates'
  numbers.
- `POST /v1/ground`: region reasoning and 2D grounding of a step's place word (`params["place"]`: "target",
  "nearest table edge", "toward target", "nearest fixture" or a fixture's name): the region in words and a pixel
  (u, v) of the observation image on it, always inside the image; an unknown place word is a 422 naming the
  known ones.

Backends: `offline` (deterministic rules, no network) and `openai` (any OpenAI-compatible chat-completions
endpoint; docs/vlm.md). Errors are `Problem` bodies; a backend failure is a 502 with code `invalid_answer`,
`configuration_error`, `service_unavailable` or `planner_error`.
"""


def get_backend(request: Request) -> PlannerBackend:
    """The app's backend (a dependency, so tests and embedders can override it)."""
    return request.app.state.backend


Backend = Annotated[PlannerBackend, Depends(get_backend)]


def _call(fn: Callable[[], T], call: str = "", backend: object = None) -> T:
    name = str(getattr(backend, "name", "") or type(backend).__name__)
    try:
        answer = fn()
    except PlannerError as exc:
        VLM_CALLS.labels(name, call, "error").inc()
        # the planner answers for its upstream (the VLM): a failure there is a bad gateway, not ours
        status = 422 if exc.code is ErrorCode.invalid_request else 502
        raise ServiceError(status, exc.code, exc.message) from exc
    VLM_CALLS.labels(name, call, "ok").inc()
    return answer


def create_app(settings: PlannerSettings | None = None, backend: PlannerBackend | None = None) -> FastAPI:
    """The planner's FastAPI app; ``backend`` defaults to the one ``settings`` names."""
    settings = settings or PlannerSettings()
    owned = backend is None
    backend = backend if backend is not None else make_backend(settings)

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        yield
        close = getattr(backend, "close", None)
        if owned and callable(close):
            close()  # the HTTP pool of a backend this app made

    app = create_service_app(title="AdaptPNP planner", description=DESCRIPTION, lifespan=lifespan)
    app.state.settings = settings
    app.state.backend = backend

    @app.post("/v1/plan", response_model=PlanResponse, responses=BACKEND_ERRORS, tags=["planner"])
    def plan(body: PlanRequest, backend: Backend) -> PlanResponse:
        """Generate a plan skeleton for the instruction from the observation and the earlier attempts."""
        return _call(lambda: backend.plan(body), "plan", backend)

    @app.post("/v1/reflect", response_model=ReflectResponse, responses=BACKEND_ERRORS, tags=["planner"])
    def reflect(body: ReflectRequest, backend: Backend) -> ReflectResponse:
        """Explain why a plan step failed and advise the next plan."""
        return _call(lambda: backend.reflect(body), "reflect", backend)

    @app.post("/v1/select", response_model=SelectResponse, responses=BACKEND_ERRORS, tags=["planner"])
    def select(body: SelectRequest, backend: Backend) -> SelectResponse:
        """Choose one of the rendered sub-goal candidates of the current step."""
        answer = _call(lambda: backend.select(body), "select", backend)
        numbers = [c.index for c in body.candidates]
        if answer.index not in numbers:
            raise ServiceError(
                502,
                ErrorCode.planner_error,
                f"backend {answer.backend!r} chose candidate {answer.index}, which was not offered ({numbers})",
            )
        return answer

    @app.post("/v1/ground", response_model=GroundResponse, responses=BACKEND_ERRORS, tags=["planner"])
    def ground(body: GroundRequest, backend: Backend) -> GroundResponse:
        """Describe the region the step's place word means and give a pixel of the observation image on it."""
        own = getattr(backend, "ground", None)
        if callable(own):
            answer = _call(lambda: own(body), "ground", backend)
        else:  # a backend without its own grounding reasons from the scene description like the offline one
            answer = _call(lambda: offline_ground(body, backend=getattr(backend, "name", "offline")), "ground", backend)
        try:
            k = view_of(body.observation, answer.view).camera.intrinsics
        except ValueError as exc:
            raise ServiceError(
                502, ErrorCode.planner_error, f"backend {answer.backend!r} grounded {answer.place!r}: {exc}"
            ) from exc
        u, v = answer.pixel
        if not (0 <= u <= k.width - 1 and 0 <= v <= k.height - 1):
            raise ServiceError(
                502,
                ErrorCode.planner_error,
                f"backend {answer.backend!r} grounded {answer.place!r} to pixel ({u:g}, {v:g}), outside the "
                f"{k.width}x{k.height} image of the {answer.view!r} view",
            )
        return answer

    @app.get("/healthz", response_model=Health, tags=["health"])
    def healthz() -> Health:
        """Liveness: the process answers."""
        return Health(status="ok", checks={"process": "ok"})

    @app.get("/readyz", response_model=Health, tags=["health"])
    def readyz() -> Health:
        """Readiness: the backend is configured (the VLM endpoint is not called)."""
        start = time.perf_counter()
        s: PlannerSettings = app.state.settings
        name = getattr(app.state.backend, "name", s.backend)
        checks = {"backend": name}
        ok = True
        if name == "openai":
            if s.openai_base_url.startswith(("http://", "https://")) and s.openai_model:
                checks["endpoint"] = f"configured ({s.openai_model})"
                checks["grounding_model"] = s.grounding_model or s.openai_model
            else:
                ok = False
                checks["endpoint"] = "PLANNER_OPENAI_BASE_URL must be an http(s) URL"
        return Health(status="ok" if ok else "unavailable", checks=checks, elapsed_s=time.perf_counter() - start)

    return app
