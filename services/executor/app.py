"""The executor's HTTP API: episodes, observations and idempotent steps (thin routes over EpisodeManager)."""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import AsyncIterator, Iterator
from contextlib import asynccontextmanager, contextmanager
from typing import Annotated

from fastapi import FastAPI, Query, Response
from fastapi.concurrency import run_in_threadpool

from adaptpnp.contracts.common import ErrorCode, Problem
from adaptpnp.contracts.execution import (
    EpisodeCreate,
    EpisodeInfo,
    EpisodeLease,
    EpisodeLeases,
    EpisodeState,
    ExecutionFeedback,
    StepRequest,
)
from adaptpnp.contracts.jobs import Health
from adaptpnp.contracts.observation import Observation
from services.common.http import ServiceError, _problem, create_service_app
from services.executor.episodes import CapacityError, EpisodeManager, EpisodeNotFoundError
from services.executor.settings import ExecutorSettings
from services.executor.skills import StepRequestError

DESCRIPTION = """\
The execution environment of AdaptPNP: a Franka Panda in pybullet with the scene of a task, and the
skills that drive objects to sub-goal poses (push, grasp, moveto, release).

An episode is created once per task (`POST /v1/episodes`, idempotent by id). Steps are idempotent by
`step_id`: a repeated id returns the stored feedback and moves nothing. A failed step reports a
closed-set error code; the world is never rolled back.
"""


@contextmanager
def _domain_errors() -> Iterator[None]:
    try:
        yield
    except EpisodeNotFoundError as exc:
        raise ServiceError(404, ErrorCode.invalid_request, str(exc)) from exc
    except StepRequestError as exc:
        raise ServiceError(422, ErrorCode.invalid_request, str(exc)) from exc
    except CapacityError as exc:
        raise CapacityFullError(exc) from exc


class CapacityFullError(ServiceError):
    """429 with a ``Retry-After`` header: every episode slot is held."""

    def __init__(self, exc: CapacityError) -> None:
        super().__init__(429, ErrorCode.service_unavailable, str(exc))
        self.retry_after_s = exc.retry_after_s


def create_app(settings: ExecutorSettings | None = None, manager: EpisodeManager | None = None) -> FastAPI:
    """The executor app. Without ``manager`` it owns a new one (closed on shutdown) built from ``settings``."""
    settings = settings or ExecutorSettings()
    owned = manager is None
    mgr = (
        manager
        if manager is not None
        else EpisodeManager(
            max_episodes=settings.max_episodes, backend=settings.backend, lease_s=settings.episode_lease_s
        )
    )

    async def sweeper() -> None:
        while True:
            await asyncio.sleep(settings.sweep_interval_s)
            await run_in_threadpool(mgr.sweep)

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        sweeping = asyncio.create_task(sweeper())
        yield
        sweeping.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await sweeping
        if owned:
            mgr.close()

    app = create_service_app(title="AdaptPNP executor", description=DESCRIPTION, lifespan=lifespan)
    app.state.settings = settings
    app.state.manager = mgr

    @app.exception_handler(CapacityFullError)
    async def _capacity_full(_: object, exc: CapacityFullError) -> Response:
        response = _problem(429, exc.message, exc.code)
        response.headers["Retry-After"] = str(max(1, round(exc.retry_after_s)))
        return response

    not_found = {404: {"model": Problem, "description": "No live episode has this id."}}

    @app.post(
        "/v1/episodes",
        response_model=EpisodeInfo,
        status_code=201,
        responses={
            200: {"model": EpisodeInfo, "description": "The episode already existed; returned unchanged."},
            429: {
                "model": Problem,
                "description": "Every episode slot is held by a live task; retry after the Retry-After seconds.",
            },
        },
        summary="Create an episode (idempotent by id)",
    )
    def create_episode(body: EpisodeCreate, response: Response) -> EpisodeInfo:
        """Build the scene with the arm; a repeated id answers 200 with the existing episode (nothing rebuilt)."""
        with _domain_errors():
            info, created = mgr.create(body)
        if not created:
            response.status_code = 200
        return info

    @app.get("/v1/episodes", response_model=EpisodeLeases, summary="List live episodes")
    def list_episodes() -> EpisodeLeases:
        """The live episodes and their idle times (the gateway's reaper deletes those of finished or lost tasks)."""
        leases = [EpisodeLease(episode_id=i, idle_s=round(idle, 3)) for i, idle in mgr.leases()]
        return EpisodeLeases(episodes=leases, max_episodes=mgr.max_episodes, lease_s=mgr.lease_s)

    @app.get("/v1/episodes/{episode_id}", response_model=EpisodeInfo, responses=not_found, summary="Get an episode")
    def get_episode(episode_id: str) -> EpisodeInfo:
        """Steps executed and simulated time of an episode."""
        with _domain_errors():
            return mgr.info(episode_id)

    @app.get(
        "/v1/episodes/{episode_id}/state",
        response_model=EpisodeState,
        responses=not_found,
        summary="Read an episode's poses",
    )
    def get_state(episode_id: str) -> EpisodeState:
        """Object poses, the grasp and the step count, without rendering: what reading a pose needs (an observation
        renders two camera views, about 0.2 s)."""
        with _domain_errors():
            return mgr.state(episode_id)

    @app.get(
        "/v1/episodes/{episode_id}/observation",
        response_model=Observation,
        responses=not_found,
        summary="Observe an episode",
    )
    def get_observation(
        episode_id: str,
        depth: Annotated[bool, Query(description="Include the depth image.")] = True,
    ) -> Observation:
        """RGB image (and depth), object poses, camera matrices and a scene description, with the arm folded away."""
        with _domain_errors():
            return mgr.observation(episode_id, depth=depth)

    @app.post(
        "/v1/episodes/{episode_id}/steps",
        response_model=ExecutionFeedback,
        responses=not_found,
        summary="Execute a plan step (idempotent by step_id)",
    )
    def execute_step(episode_id: str, body: StepRequest) -> ExecutionFeedback:
        """Run the step's skill to completion. A failed skill is a 200 with ``success: false`` and an error code;
        a step naming an unknown object, or a push/moveto without a sub-goal, is a 422."""
        with _domain_errors():
            return mgr.execute(episode_id, body)

    @app.delete("/v1/episodes/{episode_id}", status_code=204, responses=not_found, summary="Delete an episode")
    def delete_episode(episode_id: str) -> Response:
        """Free the episode's simulation."""
        with _domain_errors():
            mgr.delete(episode_id)
        return Response(status_code=204)

    @app.get("/healthz", response_model=Health, summary="Liveness")
    def healthz() -> Health:
        """The process answers."""
        return Health(status="ok", checks={"episodes": f"{len(mgr)}/{mgr.max_episodes}"})

    @app.get("/readyz", response_model=Health, summary="Readiness", responses={503: {"model": Health}})
    def readyz(response: Response) -> Health:
        """The simulator can start a physics client."""
        t0 = time.perf_counter()
        try:
            import pybullet as p

            cid = p.connect(p.DIRECT)
            p.disconnect(physicsClientId=cid)
            checks = {"pybullet": "ok"}
            status = "ok"
        except Exception as exc:  # readiness must answer, not crash
            checks = {"pybullet": f"cannot start a physics client: {exc}"}
            status = "unavailable"
            response.status_code = 503
        checks["episodes"] = f"{len(mgr)}/{mgr.max_episodes}"
        return Health(status=status, checks=checks, elapsed_s=time.perf_counter() - t0)  # type: ignore[arg-type]

    return app
