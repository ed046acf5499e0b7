"""HTTP adapter of the twin: ``POST /v1/sample``, ``POST /v1/rollouts``, ``/healthz``, ``/readyz``.

Routes parse the contract, call :func:`services.twin.pipeline.sample` (or
:func:`services.twin.rollouts.rollout_all`) and map
:class:`~services.twin.types.TwinError` onto a ``Problem`` answer.
Run with ``uvicorn --factory services.twin.app:create_app --port 8002``.
"""

from __future__ import annotations

import time
from typing import Any

from fastapi import FastAPI
from fastapi.responses import JSONResponse

from adaptpnp.contracts.common import Problem
from adaptpnp.contracts.jobs import Health
from adaptpnp.contracts.rollouts import RolloutRequest, RolloutResult
from adaptpnp.contracts.twin import SampleRequest, SampleResult
from services.common.http import ServiceError, create_service_app
from services.twin.pipeline import InlineRunner, Runner, sample
from services.twin.rollouts import InlineRolloutRunner, RolloutRunner, RolloutWorldCache, rollout_all
from services.twin.settings import TwinSettings
from services.twin.types import TwinError
from services.twin.world_cache import WorldCache

DESCRIPTION = """Digital twin of AdaptPNP: samples sub-goal object poses for a plan step around an anchor point,
settles each candidate in pybullet (the scene without the arm), drops the infeasible ones (toppled, fallen off,
interpenetrating, outside the workspace, never settled), ranks the rest by reachability and renders the top ones
as numbered visual prompts. In celery mode the candidates are simulated by twin workers over Redis."""


def _celery_ready(settings: TwinSettings, celery_app: Any) -> tuple[bool, dict[str, str]]:
    import redis

    from services.twin.worker import ping_workers, redact_url

    checks: dict[str, str] = {}
    try:
        client = redis.Redis.from_url(
            settings.redis_url,
            socket_timeout=settings.readiness_timeout_s,
            socket_connect_timeout=settings.readiness_timeout_s,
        )
        try:
            client.ping()
        finally:
            client.close()
        checks["redis"] = "ok"
    except Exception as exc:
        checks["redis"] = f"unreachable ({redact_url(settings.redis_url)}): {type(exc).__name__}: {exc}"
        checks["workers"] = "not checked: Redis is unreachable"
        return False, checks
    try:
        workers = ping_workers(celery_app, settings.readiness_timeout_s)
    except Exception as exc:
        checks["workers"] = f"ping failed: {type(exc).__name__}: {exc}"
        return False, checks
    if not workers:
        checks["workers"] = (
            f"no twin worker answered within {settings.readiness_timeout_s:.1f} s; start one with "
            f"`celery -A services.twin.worker worker -Q {settings.queue}`"
        )
        return False, checks
    checks["workers"] = f"ok: {len(workers)} ({', '.join(workers)})"
    return True, checks


def create_app(settings: TwinSettings | None = None, runner: Runner | None = None) -> FastAPI:
    """The twin's FastAPI app.

    ``runner`` defaults to an :class:`InlineRunner` in inline mode and to a
    :class:`~services.twin.worker.CeleryRunner` on a Celery app built from ``settings`` in celery mode.
    """
    settings = settings or TwinSettings()
    cache = WorldCache(settings.world_cache_size)
    celery_app = None
    if runner is None:
        if settings.mode == "celery":
            from services.twin.worker import CeleryRunner

            celery_runner = CeleryRunner.from_settings(settings)
            celery_app = celery_runner.app
            runner = celery_runner
        else:
            runner = InlineRunner(cache=cache)
    elif settings.mode == "celery":
        celery_app = getattr(runner, "app", None)
    active_runner: Runner = runner

    app = create_service_app(title="AdaptPNP twin", description=DESCRIPTION, max_body_bytes=settings.max_body_bytes)
    app.state.settings = settings
    app.state.runner = active_runner

    @app.post(
        "/v1/sample",
        response_model=SampleResult,
        responses={
            503: {"model": Problem, "description": "The twin workers or their Redis cannot be reached."},
            504: {"model": Problem, "description": "The twin workers did not finish in time."},
        },
        summary="Sample, settle, filter, rank and render sub-goal candidates for one plan step",
    )
    def sample_subgoals(request: SampleRequest) -> SampleResult:
        """Feasible sub-goal poses around the anchor, best first, the top ones with visual prompts.

        422 with code ``invalid_request`` for a bad request (unknown object, anchor off the support
        surface, a primitive without a sampler) and with code ``no_feasible_subgoal`` when every
        candidate was rejected (the message gives the counts by reason).
        """
        try:
            return sample(request, active_runner, cache=cache)
        except TwinError as exc:
            raise ServiceError(exc.status, exc.code, exc.message) from exc

    rollout_runner: RolloutRunner = (
        active_runner  # type: ignore[assignment]  # the CeleryRunner fans rollouts out too
        if hasattr(active_runner, "run_rollouts")
        else InlineRolloutRunner(RolloutWorldCache(2))
    )

    @app.post(
        "/v1/rollouts",
        response_model=RolloutResult,
        responses={
            503: {"model": Problem, "description": "The twin workers or their Redis cannot be reached."},
            504: {"model": Problem, "description": "The twin workers did not finish in time."},
        },
        summary="Roll out end-effector poke sequences from the current poses (the MPPI baseline's model)",
    )
    def rollouts(request: RolloutRequest) -> RolloutResult:
        """Every sequence simulated from the given poses with a kinematic fingertip; the poses after each poke.

        422 with code ``invalid_request`` for poses of objects the scene does not have.
        """
        try:
            return rollout_all(request, rollout_runner)
        except TwinError as exc:
            raise ServiceError(exc.status, exc.code, exc.message) from exc

    @app.get("/healthz", response_model=Health, summary="Liveness")
    def healthz() -> Health:
        """The process is up."""
        return Health(status="ok", checks={"mode": settings.mode})

    @app.get(
        "/readyz",
        response_model=Health,
        responses={503: {"model": Health, "description": "Not ready: a dependency is missing."}},
        summary="Readiness",
    )
    def readyz() -> Any:
        """Ready to sample: inline mode always; celery mode when Redis answers and at least one worker does."""
        t0 = time.perf_counter()
        if settings.mode == "inline" or celery_app is None:
            return Health(status="ok", checks={"mode": settings.mode}, elapsed_s=time.perf_counter() - t0)
        ready, checks = _celery_ready(settings, celery_app)
        health = Health(
            status="ok" if ready else "unavailable",
            checks={"mode": settings.mode, **checks},
            elapsed_s=time.perf_counter() - t0,
        )
        if ready:
            return health
        return JSONResponse(status_code=503, content=health.model_dump(mode="json"))

    return app
