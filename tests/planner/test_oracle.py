"""The oracle backend: the registered task's oracle_plan for a scene's name, the same plan on a replan, clear errors."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient
from planner_factories import box_description, failed, observation, plan_request

from adaptpnp.benchmarks import REGISTRY, BenchmarkTask, scene_name, task_for_scene, task_of_scene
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
from services.planner.backends.oracle import OracleBackend, oracle_for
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


def _register(name: str, oracle_plan) -> None:  # type: ignore[no-untyped-def]
    REGISTRY[name] = BenchmarkTask(
        name=name,
        kind="alignment",
        description="probe",
        instruction="probe",
        make_scene=None,  # type: ignore[arg-type]
        oracle_plan=oracle_plan,
    )


@pytest.fixture
def probe_tasks() -> Iterator[None]:
    """Two throwaway registered tasks: one with an oracle_plan, one without; removed afterwards."""
    _register(PROBE, probe_plan)
    _register(NO_ORACLE, None)
    try:
        yield
    finally:
        for name in (PROBE, NO_ORACLE):
            REGISTRY.pop(name, None)


def described(name: str) -> SceneDescription:
    return box_description().model_copy(update={"scene_name": name})


@pytest.mark.parametrize(
    ("name", "task"),
    [("tool_hook-3", "tool_hook"), ("box-0", "box"), ("tool_pusher-1042", "tool_pusher"), ("my-scene-7", "my-scene")],
)
def test_task_is_the_prefix_before_the_last_seed(name: str, task: str) -> None:
    assert task_of_scene(name) == task


@pytest.mark.parametrize("name", ["", "box", "box-", "box-x", "-3"])
def test_names_without_a_seed_have_no_task(name: str) -> None:
    assert task_of_scene(name) is None
    assert task_for_scene(name) is None


@pytest.mark.parametrize("task", sorted(REGISTRY))
def test_every_registered_task_names_its_scenes_for_the_oracle_and_registers_one(task: str) -> None:
    assert scene_name(task, 1042) == f"{task}-1042"
    assert task_for_scene(scene_name(task, 1042)) is REGISTRY[task]
    assert callable(REGISTRY[task].oracle_plan)


def test_plan_answers_with_the_registered_tasks_oracle(probe_tasks: None) -> None:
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


@pytest.mark.parametrize("name", ["kitchen-3", "my own scene", "", "box"])
def test_scene_without_a_registered_task_is_a_planner_error(name: str) -> None:
    with pytest.raises(PlannerError) as err:
        OracleBackend().plan(plan_request(description=described(name)))
    assert err.value.code is ErrorCode.planner_error
    assert f"no oracle for scene {name!r}" in err.value.message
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
