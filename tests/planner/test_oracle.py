"""The oracle backend: dispatch on the scene name's task prefix, the same plan on a replan, clear errors."""

from __future__ import annotations

import sys
import types
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient
from planner_factories import box_description, failed, observation, plan_request

from adaptpnp.benchmarks import REGISTRY, BenchmarkTask
from adaptpnp.contracts import (
    CandidateView,
    ErrorCode,
    ErrorInfo,
    PlanSkeleton,
    PlanStep,
    Pose,
    Primitive,
    ReflectRequest,
    SceneDescription,
    SelectRequest,
)
from adaptpnp.geometry import quat_from_yaw
from services.planner.app import create_app
from services.planner.backends import make_backend
from services.planner.backends.oracle import OracleBackend, oracle_for, task_of_scene
from services.planner.base import PlannerError
from services.planner.offline.backend import OfflineBackend
from services.planner.settings import PlannerSettings

PROBE = "oracle_probe"
NO_ORACLE = "oracle_probe_without_plan"


def probe_plan(description: SceneDescription) -> PlanSkeleton:
    """A scripted plan that depends on the description (so dispatch is seen to pass it through)."""
    obj = description.target_object
    return PlanSkeleton(
        steps=[
            PlanStep(primitive=Primitive.push, object=obj, params={"place": "nearest table edge"}),
            PlanStep(primitive=Primitive.grasp, object=obj),
            PlanStep(primitive=Primitive.moveto, object=obj, params={"place": "target"}),
            PlanStep(primitive=Primitive.release),
        ],
        reasoning="probe oracle",
    )


def _register(name: str, module: types.ModuleType) -> None:
    sys.modules[f"adaptpnp.benchmarks.{name}"] = module
    REGISTRY[name] = BenchmarkTask(
        name=name, kind="alignment", description="probe", instruction="probe", make_scene=None
    )  # type: ignore[arg-type]


@pytest.fixture
def probe_tasks() -> Iterator[None]:
    """Two throwaway registered tasks: one with an oracle_plan, one without; removed afterwards."""
    with_plan = types.ModuleType(f"adaptpnp.benchmarks.{PROBE}")
    with_plan.oracle_plan = probe_plan  # type: ignore[attr-defined]
    _register(PROBE, with_plan)
    _register(NO_ORACLE, types.ModuleType(f"adaptpnp.benchmarks.{NO_ORACLE}"))
    try:
        yield
    finally:
        for name in (PROBE, NO_ORACLE):
            REGISTRY.pop(name, None)
            sys.modules.pop(f"adaptpnp.benchmarks.{name}", None)


def described(scene_name: str) -> SceneDescription:
    return box_description().model_copy(update={"scene_name": scene_name})


@pytest.mark.parametrize(
    ("scene_name", "task"),
    [("tool_hook-3", "tool_hook"), ("box-0", "box"), ("tool_pusher-1042", "tool_pusher"), ("my-scene-7", "my-scene")],
)
def test_task_is_the_prefix_before_the_last_seed(scene_name: str, task: str) -> None:
    assert task_of_scene(scene_name) == task


@pytest.mark.parametrize("scene_name", ["", "box", "box-", "box-x", "-3"])
def test_names_without_a_seed_have_no_task(scene_name: str) -> None:
    assert task_of_scene(scene_name) is None


def test_plan_dispatches_to_the_task_modules_oracle(probe_tasks: None) -> None:
    d = described(f"{PROBE}-3")
    response = OracleBackend().plan(plan_request(description=d))
    assert response.backend == "oracle" and response.model == f"oracle:{PROBE}"
    assert response.plan.steps == probe_plan(d).steps
    assert PROBE in response.plan.reasoning and "probe oracle" in response.plan.reasoning


def test_replan_returns_the_same_plan_and_says_why(probe_tasks: None) -> None:
    d = described(f"{PROBE}-3")
    backend = OracleBackend()
    first = backend.plan(plan_request(description=d)).plan
    again = backend.plan(plan_request([failed(first, 1, ErrorCode.slipped)], description=d)).plan
    assert again.steps == first.steps
    assert "slipped" in again.reasoning and "skills" in again.reasoning


@pytest.mark.parametrize("scene_name", ["kitchen-3", "my own scene", "", "box"])
def test_scene_without_a_registered_task_is_a_planner_error(scene_name: str) -> None:
    with pytest.raises(PlannerError) as err:
        OracleBackend().plan(plan_request(description=described(scene_name)))
    assert err.value.code is ErrorCode.planner_error
    assert f"no oracle for scene {scene_name!r}" in err.value.message
    assert "offline" in err.value.message  # says what to do instead


def test_registered_task_without_oracle_plan_is_a_planner_error(probe_tasks: None) -> None:
    with pytest.raises(PlannerError) as err:
        oracle_for(f"{NO_ORACLE}-0")
    assert err.value.code is ErrorCode.planner_error
    assert "defines no oracle_plan" in err.value.message


def test_an_oracle_naming_an_unknown_object_is_rejected(probe_tasks: None) -> None:
    d = described(f"{PROBE}-1").model_copy(update={"target_object": "ghost"})
    with pytest.raises(PlannerError) as err:
        OracleBackend().plan(plan_request(description=d))
    assert err.value.code is ErrorCode.planner_error and "ghost" in err.value.message


def test_reflection_states_the_failed_step_and_error() -> None:
    plan = probe_plan(box_description())
    answer = OracleBackend().reflect(
        ReflectRequest(
            instruction="Move the box.",
            plan=plan,
            failed_step=2,
            error=ErrorInfo(code=ErrorCode.ik_failure, message="no IK solution at (0.9, 0.1, 0.2)"),
            observation=observation(),
        )
    )
    assert answer.backend == "oracle"
    assert "moveto(box, place=target)" in answer.reflection.cause
    assert "ik_failure" in answer.reflection.cause and "no IK solution" in answer.reflection.cause
    with pytest.raises(PlannerError) as err:
        OracleBackend().reflect(
            ReflectRequest(
                instruction="Move the box.",
                plan=plan,
                failed_step=9,
                error=ErrorInfo(code=ErrorCode.ik_failure, message="x"),
                observation=observation(),
            )
        )
    assert err.value.code is ErrorCode.invalid_request


@pytest.mark.parametrize("place", ["target", "nearest table edge"])
def test_selection_is_the_offline_selectors(place: str) -> None:
    d = box_description()
    tp = d.target_pose
    assert tp is not None
    candidates = [
        CandidateView(index=0, pose=Pose(position=(0.40, 0.20, 0.03), orientation=quat_from_yaw(0.0))),
        CandidateView(index=1, pose=Pose(position=tp.position, orientation=tp.orientation)),
        CandidateView(index=2, pose=Pose(position=(0.50, 0.00, 0.03), orientation=quat_from_yaw(1.0))),
    ]
    request = SelectRequest(
        instruction="Move the box.",
        step=PlanStep(primitive=Primitive.push, object="box", params={"place": place}),
        candidates=candidates,
        description=d,
    )
    ours, offline = OracleBackend().select(request), OfflineBackend().select(request)
    assert ours.backend == "oracle" and ours.index == offline.index and ours.reasoning == offline.reasoning
    assert ours.index == (1 if place == "target" else 0)


def test_settings_pick_the_oracle_and_the_app_maps_its_errors() -> None:
    settings = PlannerSettings(backend="oracle")
    assert isinstance(make_backend(settings), OracleBackend)
    with TestClient(create_app(settings)) as client:
        body = plan_request(description=described("kitchen-3")).model_dump(mode="json")
        r = client.post("/v1/plan", json=body)
        assert r.status_code == 502
        assert r.json()["code"] == "planner_error" and "no oracle for scene 'kitchen-3'" in r.json()["detail"]
        assert client.get("/readyz").json()["checks"]["backend"] == "oracle"
