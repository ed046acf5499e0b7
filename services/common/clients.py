"""Typed synchronous HTTP clients of the planner, twin and executor services.

One method per endpoint, taking and returning the wire contracts. Every call has an explicit
timeout. A 4xx/5xx answer raises :class:`ServiceCallError` carrying the ``ErrorInfo`` parsed
from the service's ``Problem`` body; a connection failure or timeout raises it with code
``service_unavailable`` (connection) or ``timeout`` and a message naming the service (never its address:
messages reach API clients; the URL is on the exception's ``url`` for logs). Every call carries the
stack's internal token (:mod:`services.common.auth`) when one is set.

Embedded mode passes an in-process ``httpx`` transport (or a ready ``httpx.Client``), so the
same client code talks to an ASGI app in this process or to a server across the network::

    planner = PlannerClient("http://planner", transport=in_process_transport)
    plan = planner.plan(PlanRequest(...))
"""

from __future__ import annotations

import os
import random
import time
from dataclasses import dataclass
from typing import Any, Self, TypeVar

import httpx
from pydantic import BaseModel, ValidationError

from adaptpnp.contracts import (
    EpisodeCreate,
    EpisodeInfo,
    EpisodeState,
    ErrorCode,
    ErrorInfo,
    ExecutionFeedback,
    Health,
    Observation,
    PlanRequest,
    PlanResponse,
    Problem,
    ReflectRequest,
    ReflectResponse,
    SampleRequest,
    SampleResult,
    SelectRequest,
    SelectResponse,
    StepRequest,
)
from adaptpnp.contracts.execution import EpisodeLeases
from adaptpnp.contracts.grounding import GroundRequest, GroundResponse
from adaptpnp.contracts.rollouts import RolloutRequest, RolloutResult
from services.common.auth import bearer_headers, internal_token
from services.common.logging import context_headers

M = TypeVar("M", bound=BaseModel)

#: Seconds to establish a connection to any service.
CONNECT_TIMEOUT_S = 5.0
#: Seconds a health probe may take.
HEALTH_TIMEOUT_S = 3.0


class ServiceCallError(Exception):
    """A downstream service answered 4xx/5xx, could not be reached, or answered something unreadable.

    ``status`` is the HTTP status, or 503 when no answer came (connection refused, DNS, timeout);
    ``error`` is the closed-set code and message; ``service`` and ``url`` say who was called.
    """

    def __init__(self, status: int, error: ErrorInfo, *, service: str = "", url: str = "") -> None:
        super().__init__(f"{service or 'service'} {url}: {status} {error.code.value}: {error.message}")
        self.status = status
        self.error = error
        self.service = service
        self.url = url


def _error_from_response(service: str, response: httpx.Response) -> ErrorInfo:
    try:
        problem = Problem.model_validate_json(response.content)
        return ErrorInfo(code=problem.code, message=problem.detail)
    except ValidationError:
        # summarised, never echoed: an upstream body may quote addresses, headers or credentials
        kind = response.headers.get("content-type", "").split(";")[0].strip() or "no content type"
        snippet = f"{len(response.content)} bytes, {kind}"
        code = ErrorCode.internal_error if response.status_code >= 500 else ErrorCode.invalid_request
        return ErrorInfo(
            code=code,
            message=f"{service} answered {response.status_code} without a Problem body ({snippet})",
        )


class ServiceClient:
    """Base of the typed clients: one ``httpx.Client`` per instance, JSON in and out, errors mapped.

    Give ``client`` to share an existing ``httpx.Client`` (it is then not closed by :meth:`close`),
    or ``transport`` (e.g. an in-process ASGI transport) to build a client over it.
    ``timeout_s`` is the read timeout of the slow operations (plan, sample, step).
    """

    service = "service"
    default_timeout_s = 60.0

    def __init__(
        self,
        base_url: str,
        *,
        client: httpx.Client | None = None,
        transport: httpx.BaseTransport | None = None,
        timeout_s: float | None = None,
        token: str | None = None,
    ) -> None:
        if client is not None and transport is not None:
            raise ValueError("give either client or transport, not both")
        self.base_url = base_url.rstrip("/")
        self.timeout_s = float(timeout_s if timeout_s is not None else self.default_timeout_s)
        self._owns_client = client is None
        # the stack's internal token (ADAPTPNP_INTERNAL_TOKEN unless given), sent on every call
        self._auth = bearer_headers(token if token is not None else internal_token())
        self._client = client or httpx.Client(transport=transport)

    # -- plumbing -------------------------------------------------------------------------------
    def _timeout(self, read_s: float) -> httpx.Timeout:
        return httpx.Timeout(read_s, connect=min(CONNECT_TIMEOUT_S, read_s))

    #: Extra tries of a call that found the service unreachable or answering 503 ``service_unavailable``
    #: (a service starting or restarting); every call here is idempotent, so a retry is safe. Set per
    #: instance (the gateway sets GATEWAY_CALL_RETRIES); 0 keeps one try.
    retries: int = 0
    #: First backoff between tries, seconds (doubling, full jitter, capped at 8 s).
    backoff_s: float = 0.5

    def _request(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        """One call, tried again up to ``retries`` times with backoff and jitter while the service is unavailable."""
        attempt = 0
        while True:
            try:
                return self._request_once(method, path, **kwargs)
            except ServiceCallError as exc:
                probe = path in ("/healthz", "/readyz")  # a probe reports the state now, it does not wait
                if probe or attempt >= self.retries or exc.status != 503:
                    raise
                if exc.error.code is not ErrorCode.service_unavailable:
                    raise
                time.sleep(min(8.0, self.backoff_s * 2**attempt) * (0.5 + 0.5 * random.random()))
                attempt += 1

    def _request_once(
        self,
        method: str,
        path: str,
        *,
        body: BaseModel | None = None,
        params: dict[str, Any] | None = None,
        timeout_s: float | None = None,
        allow_status: tuple[int, ...] = (),
    ) -> httpx.Response:
        url = f"{self.base_url}{path}"
        content = body.model_dump_json().encode() if body is not None else None
        headers = {"content-type": "application/json"} if content is not None else {}
        headers.update(self._auth)
        headers.update(context_headers())  # the task's ids, for the log lines of the service's work on it
        try:
            response = self._client.request(
                method,
                url,
                content=content,
                headers=headers,
                params=params,
                timeout=self._timeout(timeout_s if timeout_s is not None else self.timeout_s),
            )
        except httpx.TimeoutException as exc:
            if isinstance(exc, httpx.ConnectTimeout | httpx.PoolTimeout):
                raise self._unavailable(url, exc) from exc
            raise ServiceCallError(
                503,
                ErrorInfo(
                    code=ErrorCode.timeout,
                    message=f"{self.service} did not answer in time ({type(exc).__name__}); "
                    "check that it is running and not overloaded, or raise its timeout",
                ),
                service=self.service,
                url=url,
            ) from exc
        except httpx.TransportError as exc:
            raise self._unavailable(url, exc) from exc
        if response.status_code >= 400 and response.status_code not in allow_status:
            raise ServiceCallError(
                response.status_code, _error_from_response(self.service, response), service=self.service, url=url
            )
        return response

    def _unavailable(self, url: str, exc: Exception) -> ServiceCallError:
        return ServiceCallError(
            503,
            ErrorInfo(
                code=ErrorCode.service_unavailable,
                message=f"cannot reach the {self.service} service ({type(exc).__name__}); "
                "start it or fix its URL in the settings",
            ),
            service=self.service,
            url=url,
        )

    def _parse(self, model: type[M], response: httpx.Response) -> M:
        try:
            return model.model_validate_json(response.content)
        except ValidationError as exc:
            raise ServiceCallError(
                502,
                ErrorInfo(
                    code=ErrorCode.internal_error,
                    message=f"{self.service} answered a body that is not a valid "
                    f"{model.__name__}: {exc.errors()[0]['msg'] if exc.errors() else exc}",
                ),
                service=self.service,
                url=str(response.request.url),
            ) from exc

    def _call(self, model: type[M], method: str, path: str, **kwargs: Any) -> M:
        return self._parse(model, self._request(method, path, **kwargs))

    # -- shared endpoints -----------------------------------------------------------------------
    def healthz(self) -> Health:
        """``GET /healthz``: whether the process is alive."""
        return self._call(Health, "GET", "/healthz", timeout_s=HEALTH_TIMEOUT_S)

    def readyz(self) -> Health:
        """``GET /readyz``: whether the service's dependencies are up (a 503 Health answer is returned, not raised)."""
        return self._call(Health, "GET", "/readyz", timeout_s=HEALTH_TIMEOUT_S, allow_status=(503,))

    def close(self) -> None:
        """Close the underlying ``httpx.Client`` if this instance created it."""
        if self._owns_client:
            self._client.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


#: How much longer than the planner's per-call budget the gateway waits for one planner answer, seconds.
PLANNER_TIMEOUT_MARGIN_S = 15.0
#: The planner's per-call budget when ``PLANNER_BUDGET_S`` is unset (``PlannerSettings.budget_s``'s default).
PLANNER_DEFAULT_BUDGET_S = 60.0


def planner_timeout_s() -> float:
    """The gateway's read timeout for one planner call: ``PLANNER_BUDGET_S`` (the planner's own setting, read from
    the same environment) plus :data:`PLANNER_TIMEOUT_MARGIN_S`, so the planner's budget cuts first and says so."""
    try:
        budget = float(os.environ.get("PLANNER_BUDGET_S", PLANNER_DEFAULT_BUDGET_S))
    except ValueError:
        budget = PLANNER_DEFAULT_BUDGET_S
    return max(budget, 1.0) + PLANNER_TIMEOUT_MARGIN_S


class PlannerClient(ServiceClient):
    """Client of the planner service (plan, reflect, select, ground); its read timeout is :func:`planner_timeout_s`."""

    service = "planner"

    @property
    def default_timeout_s(self) -> float:  # type: ignore[override]
        return planner_timeout_s()

    def plan(self, request: PlanRequest) -> PlanResponse:
        """``POST /v1/plan``: a plan skeleton for the instruction and observation."""
        return self._call(PlanResponse, "POST", "/v1/plan", body=request)

    def reflect(self, request: ReflectRequest) -> ReflectResponse:
        """``POST /v1/reflect``: why a step failed and what to do differently."""
        return self._call(ReflectResponse, "POST", "/v1/reflect", body=request)

    def select(self, request: SelectRequest) -> SelectResponse:
        """``POST /v1/select``: pick one of the rendered sub-goal candidates."""
        return self._call(SelectResponse, "POST", "/v1/select", body=request)

    def ground(self, request: GroundRequest) -> GroundResponse:
        """``POST /v1/ground``: the region a step's place word means and a pixel of the image on it."""
        return self._call(GroundResponse, "POST", "/v1/ground", body=request)


class TwinClient(ServiceClient):
    """Client of the digital twin service (sub-goal sampling)."""

    service = "twin"
    default_timeout_s = 300.0

    def sample(self, request: SampleRequest) -> SampleResult:
        """``POST /v1/sample``: settled, feasible, ranked sub-goal candidates."""
        return self._call(SampleResult, "POST", "/v1/sample", body=request)

    def rollouts(self, request: RolloutRequest) -> RolloutResult:
        """``POST /v1/rollouts``: poke sequences simulated from the current poses (the MPPI baseline's model)."""
        return self._call(RolloutResult, "POST", "/v1/rollouts", body=request)


class ExecutorClient(ServiceClient):
    """Client of the executor service (episodes, observations, steps)."""

    service = "executor"
    default_timeout_s = 600.0

    def create_episode(self, request: EpisodeCreate) -> EpisodeInfo:
        """``POST /v1/episodes``: build the scene (a repeated id returns the existing episode)."""
        return self._call(EpisodeInfo, "POST", "/v1/episodes", body=request, timeout_s=120.0)

    def get_episode(self, episode_id: str) -> EpisodeInfo:
        """``GET /v1/episodes/{episode_id}``."""
        return self._call(EpisodeInfo, "GET", f"/v1/episodes/{episode_id}", timeout_s=30.0)

    def state(self, episode_id: str) -> EpisodeState:
        """``GET /v1/episodes/{episode_id}/state``: object poses and the grasp, nothing rendered."""
        return self._call(EpisodeState, "GET", f"/v1/episodes/{episode_id}/state", timeout_s=60.0)

    def observation(self, episode_id: str, *, depth: bool = False) -> Observation:
        """``GET /v1/episodes/{episode_id}/observation``: image, poses, camera and scene description."""
        return self._call(
            Observation,
            "GET",
            f"/v1/episodes/{episode_id}/observation",
            params={"depth": "true" if depth else "false"},
            timeout_s=60.0,
        )

    def step(self, episode_id: str, request: StepRequest) -> ExecutionFeedback:
        """``POST /v1/episodes/{episode_id}/steps``: execute one step (idempotent by ``step_id``)."""
        return self._call(ExecutionFeedback, "POST", f"/v1/episodes/{episode_id}/steps", body=request)

    def list_episodes(self) -> EpisodeLeases:
        """``GET /v1/episodes``: the live episodes and how long each has been idle."""
        return self._call(EpisodeLeases, "GET", "/v1/episodes", timeout_s=30.0)

    def delete_episode(self, episode_id: str) -> None:
        """``DELETE /v1/episodes/{episode_id}``: free the episode's simulation."""
        self._request("DELETE", f"/v1/episodes/{episode_id}", timeout_s=30.0)


@dataclass
class Clients:
    """The three downstream clients the gateway's episode loop uses."""

    planner: PlannerClient
    twin: TwinClient
    executor: ExecutorClient

    @classmethod
    def from_urls(
        cls,
        planner_url: str,
        twin_url: str,
        executor_url: str,
        *,
        transports: dict[str, httpx.BaseTransport] | None = None,
        token: str | None = None,
    ) -> Clients:
        """Clients over the network, or over in-process transports keyed ``planner``/``twin``/``executor``.

        ``token``: the internal token they send (default: ``ADAPTPNP_INTERNAL_TOKEN``).
        """
        t = transports or {}
        return cls(
            planner=PlannerClient(planner_url, transport=t.get("planner"), token=token),
            twin=TwinClient(twin_url, transport=t.get("twin"), token=token),
            executor=ExecutorClient(executor_url, transport=t.get("executor"), token=token),
        )

    def close(self) -> None:
        """Close all three clients."""
        for c in (self.planner, self.twin, self.executor):
            close = getattr(c, "close", None)
            if close is not None:
                close()
