"""The planner's HTTP routes with the offline backend, in process."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient
from planner_factories import box_description, failed, observation, plan_request, png_image

from adaptpnp.contracts import (
    CandidateView,
    ErrorCode,
    ErrorInfo,
    Health,
    PlanResponse,
    PlanStep,
    Pose,
    Primitive,
    Problem,
    ReflectRequest,
    ReflectResponse,
    SelectRequest,
    SelectResponse,
)
from services.planner.app import create_app
from services.planner.base import PlannerError
from services.planner.offline.backend import OfflineBackend
from services.planner.settings import PlannerSettings


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(PlannerSettings(backend="offline")), raise_server_exceptions=False) as c:
        yield c


def problem(r, status: int) -> Problem:  # type: ignore[no-untyped-def]
    assert r.status_code == status, r.text
    return Problem.model_validate(r.json())


def test_plan_then_replan_over_http(client: TestClient) -> None:
    r = client.post("/v1/plan", json=plan_request().model_dump(mode="json"))
    assert r.status_code == 200, r.text
    first = PlanResponse.model_validate(r.json())
    assert first.backend == "offline" and first.plan.steps[0].primitive is Primitive.grasp
    req = plan_request([failed(first.plan, 0, ErrorCode.no_grasp_found)])
    second = PlanResponse.model_validate(client.post("/v1/plan", json=req.model_dump(mode="json")).json())
    assert [s.label() for s in second.plan.steps] == ["push(box, place=target)"]


def test_reflect_over_http(client: TestClient) -> None:
    plan = OfflineBackend().plan(plan_request()).plan
    req = ReflectRequest(
        instruction="Move the box.",
        plan=plan,
        failed_step=0,
        error=ErrorInfo(code=ErrorCode.no_grasp_found, message="no grasp"),
        observation=observation(),
    )
    r = client.post("/v1/reflect", json=req.model_dump(mode="json"))
    assert r.status_code == 200, r.text
    assert "0.080 m opening" in ReflectResponse.model_validate(r.json()).reflection.cause
    past = req.model_copy(update={"failed_step": 9})
    assert (
        "past the plan's last step"
        in problem(client.post("/v1/reflect", json=past.model_dump(mode="json")), 422).detail
    )


def select_request(indexes: list[int]) -> SelectRequest:
    return SelectRequest(
        instruction="Move the box to the target pose.",
        step=PlanStep(primitive=Primitive.push, object="box", params={"place": "target"}),
        candidates=[
            CandidateView(index=i, pose=Pose(position=(0.62 + 0.02 * k, -0.12, 0.03)), image=png_image())
            for k, i in enumerate(indexes)
        ],
        description=box_description(),
    )


def test_select_over_http(client: TestClient) -> None:
    r = client.post("/v1/select", json=select_request([0, 1, 2]).model_dump(mode="json"))
    assert r.status_code == 200, r.text
    assert SelectResponse.model_validate(r.json()).index == 0
    p = problem(client.post("/v1/select", json=select_request([1, 1]).model_dump(mode="json")), 422)
    assert p.code is ErrorCode.invalid_request and "repeated" in p.detail


class WildSelector(OfflineBackend):
    """A broken backend choosing a candidate that was never offered."""

    def select(self, request: SelectRequest) -> SelectResponse:
        return SelectResponse(index=99, backend="wild")


class FailingPlanner(OfflineBackend):
    def plan(self, request):  # type: ignore[no-untyped-def]
        raise PlannerError(ErrorCode.service_unavailable, "VLM endpoint down; retry later")


def test_backend_errors_are_502_problems() -> None:
    with TestClient(create_app(PlannerSettings(), WildSelector())) as c:
        p = problem(c.post("/v1/select", json=select_request([0, 1]).model_dump(mode="json")), 502)
        assert p.code is ErrorCode.planner_error and "99" in p.detail
    with TestClient(create_app(PlannerSettings(), FailingPlanner())) as c:
        p = problem(c.post("/v1/plan", json=plan_request().model_dump(mode="json")), 502)
        assert p.code is ErrorCode.service_unavailable and p.detail == "VLM endpoint down; retry later"


def _bad_bodies() -> list[tuple[str, dict[str, object]]]:
    good = plan_request().model_dump(mode="json")
    no_obs = {k: v for k, v in good.items() if k != "observation"}
    return [
        ("missing field", no_obs),
        ("extra field", {**good, "colour": "red"}),
        ("empty instruction", {**good, "instruction": ""}),
        ("wrong type", {**good, "history": "none"}),
        ("bad history entry", {**good, "history": [{"attempt": -1}]}),
        (
            "zero quaternion",
            {
                **good,
                "observation": {
                    **good["observation"],
                    "object_poses": {"box": {"position": [0, 0, 0], "orientation": [0, 0, 0, 0]}},
                },
            },
        ),
    ]


@pytest.mark.parametrize(("why", "body"), _bad_bodies(), ids=[w for w, _ in _bad_bodies()])
def test_invalid_plan_bodies_are_422_problems(client: TestClient, why: str, body: dict[str, object]) -> None:
    p = problem(client.post("/v1/plan", json=body), 422)
    assert p.code is ErrorCode.invalid_request and p.errors, why


@pytest.mark.parametrize("path", ["/v1/plan", "/v1/reflect", "/v1/select"])
@pytest.mark.parametrize(
    "content", [b"", b"{", b"null", b"[]", b'"text"', b"\xff\xfe", b'{"instruction": 5}'], ids=repr
)
def test_malformed_bodies_are_422_never_500(client: TestClient, path: str, content: bytes) -> None:
    r = client.post(path, content=content, headers={"content-type": "application/json"})
    p = problem(r, 422)
    assert p.code is ErrorCode.invalid_request


def test_non_json_content_type_is_422(client: TestClient) -> None:
    r = client.post("/v1/plan", content=b"instruction=x", headers={"content-type": "application/x-www-form-urlencoded"})
    problem(r, 422)


def test_select_with_a_candidate_list_of_the_wrong_size_is_422(client: TestClient) -> None:
    body = select_request([0]).model_dump(mode="json")
    body["candidates"] = []
    problem(client.post("/v1/select", json=body), 422)


def test_health_and_readiness(client: TestClient) -> None:
    assert Health.model_validate(client.get("/healthz").json()).status == "ok"
    ready = Health.model_validate(client.get("/readyz").json())
    assert ready.status == "ok" and ready.checks["backend"] == "offline"


def test_readiness_of_a_misconfigured_openai_backend() -> None:
    settings = PlannerSettings(backend="openai", openai_base_url="api.example/v1")
    with TestClient(create_app(settings)) as c:
        ready = Health.model_validate(c.get("/readyz").json())
    assert ready.status == "unavailable" and "PLANNER_OPENAI_BASE_URL" in ready.checks["endpoint"]


def test_openapi_documents_the_routes() -> None:
    spec = create_app(PlannerSettings()).openapi()
    ops = {op["operationId"]: op for path in spec["paths"].values() for op in path.values()}
    assert set(ops) == {"plan", "reflect", "select", "ground", "healthz", "readyz"}
    for name in ("plan", "reflect", "select", "ground"):
        assert {"200", "422", "502"} <= set(ops[name]["responses"])
        assert ops[name]["responses"]["502"]["content"]["application/json"]["schema"]["$ref"].endswith("/Problem")
