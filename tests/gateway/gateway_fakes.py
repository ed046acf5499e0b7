"""Fakes of the gateway tests: fakeredis, an inline queue and scripted downstream clients.

The ``Scripted*Client`` classes implement the same methods as ``services.common.clients`` and answer with
valid contracts following a script. They exist only to test the gateway's control flow (replans,
redelivery, idempotency); the real planner, twin and executor are exercised by the integration
tests. The scripted executor is honest about the one property the loop relies on: a successful
step moves the object to the sub-goal, and a repeated ``step_id`` moves nothing.
"""

from __future__ import annotations

import base64
import io
import math
from typing import Any

import fakeredis
from fastapi.testclient import TestClient
from PIL import Image

from adaptpnp.contracts import (
    CameraInfo,
    CameraIntrinsics,
    Candidate,
    EncodedImage,
    EpisodeCreate,
    EpisodeInfo,
    EpisodeState,
    ErrorCode,
    ErrorInfo,
    ExecutionFeedback,
    Health,
    HeldObject,
    Observation,
    PlanRequest,
    PlanResponse,
    PlanSkeleton,
    PlanStep,
    Pose,
    Primitive,
    Reflection,
    ReflectRequest,
    ReflectResponse,
    SampleRequest,
    SampleResult,
    SceneDescription,
    SceneSpec,
    SelectRequest,
    SelectResponse,
    Status,
    StepRequest,
    Task,
    TaskOptions,
)
from adaptpnp.geometry import quat_from_yaw, yaw_of
from services.common.clients import Clients, ServiceCallError
from services.gateway.app import create_app
from services.gateway.queue import InlineQueue
from services.gateway.settings import GatewaySettings
from services.gateway.store import utcnow


def png(color: tuple[int, int, int] = (200, 30, 30)) -> EncodedImage:
    buf = io.BytesIO()
    Image.new("RGB", (8, 6), color).save(buf, format="PNG")
    return EncodedImage(width=8, height=6, data=base64.b64encode(buf.getvalue()).decode())


def queued_task(task_id: str = "task-1", **overrides: Any) -> Task:
    """A queued task record (a custom scene, seed 0, default options) as the store keeps one; ``overrides``
    replace its fields."""
    now = utcnow()
    fields: dict[str, Any] = {
        "id": task_id,
        "instruction": "align the box",
        "scene_source": "custom",
        "seed": 0,
        "options": TaskOptions(),
        "status": Status.queued,
        "created_at": now,
        "updated_at": now,
    }
    return Task(**{**fields, **overrides})


def scene_dict(**overrides: Any) -> dict[str, Any]:
    """A hand-built alignment scene: one box on the default table, a target 10 cm away turned 30 degrees."""
    spec: dict[str, Any] = {
        "name": "test-box",
        "kind": "alignment",
        "objects": [
            {
                "name": "box",
                "size": [0.2, 0.12, 0.06],
                "pose": {"position": [0.5, -0.1, 0.03], "orientation": [0, 0, 0, 1]},
                "mass": 0.5,
            }
        ],
        "camera": {"extrinsics": {"position": [0.5, 0.0, 1.2], "orientation": [1, 0, 0, 0]}},
        "target": {
            "object": "box",
            "pose": {"position": [0.5, 0.0, 0.03], "orientation": list(quat_from_yaw(math.radians(30)))},
        },
    }
    spec.update(overrides)
    return spec


def make_scene(**overrides: Any) -> SceneSpec:
    return SceneSpec.model_validate(scene_dict(**overrides))


PUSH_PLAN = PlanSkeleton(steps=[PlanStep(primitive="push", object="box", params={"place": "target"})], reasoning="push")


class ScriptedPlannerClient:
    """Plans from a list (one per plan call, the last repeated); fixed reflections; selects ``select_index``."""

    def __init__(
        self,
        plans: list[PlanSkeleton] | None = None,
        *,
        select_index: int = 0,
        plan_error: ErrorInfo | None = None,
        down: bool = False,
    ) -> None:
        self.plans = plans or [PUSH_PLAN]
        self.select_index = select_index
        self.plan_error = plan_error
        self.down = down
        self.plan_requests: list[PlanRequest] = []
        self.reflect_requests: list[ReflectRequest] = []
        self.select_requests: list[SelectRequest] = []

    def plan(self, request: PlanRequest) -> PlanResponse:
        if self.plan_error is not None:
            raise ServiceCallError(503, self.plan_error, service="planner", url="scripted://planner/v1/plan")
        self.plan_requests.append(request)
        plan = self.plans[min(len(self.plan_requests) - 1, len(self.plans) - 1)]
        return PlanResponse(plan=plan, backend="scripted")

    def reflect(self, request: ReflectRequest) -> ReflectResponse:
        self.reflect_requests.append(request)
        cause = f"step {request.failed_step} failed with {request.error.code.value}"
        return ReflectResponse(reflection=Reflection(cause=cause, advice="try again"), backend="scripted")

    def select(self, request: SelectRequest) -> SelectResponse:
        self.select_requests.append(request)
        return SelectResponse(index=self.select_index, reasoning="scripted choice", backend="scripted")

    def healthz(self) -> Health:
        if self.down:
            raise ServiceCallError(
                503,
                ErrorInfo(code=ErrorCode.service_unavailable, message="cannot reach the planner at scripted://"),
                service="planner",
            )
        return Health(status="ok")

    def close(self) -> None:
        pass


class ScriptedTwinClient:
    """Four candidates around the anchor (shifted ``offset_m`` along x); none for call numbers in ``empty_calls``."""

    def __init__(self, *, offset_m: float = 0.0, empty_calls: set[int] | None = None) -> None:
        self.offset_m = offset_m
        self.empty_calls = empty_calls or set()
        self.requests: list[SampleRequest] = []

    def sample(self, request: SampleRequest) -> SampleResult:
        self.requests.append(request)
        if len(self.requests) - 1 in self.empty_calls:
            return SampleResult(
                candidates=[], n_sampled=request.n_candidates, n_feasible=0, rejected={"toppled": 5}, elapsed_s=0.01
            )
        current = request.object_poses[request.step.object or ""]
        yaw = request.anchor_yaw if request.anchor_yaw is not None else yaw_of(current.orientation)
        candidates = []
        for k in range(4):
            x, y, _ = request.anchor
            position = (x + self.offset_m + 0.002 * k, y, current.position[2])
            pose = Pose(position=position, orientation=quat_from_yaw(yaw))
            image = png((0, 0, 50 * k))
            candidates.append(Candidate(index=k, sample_id=k, pose=pose, score=1.0 - 0.1 * k, image=image))
        return SampleResult(
            candidates=candidates, n_sampled=request.n_candidates, n_feasible=4, rejected={}, elapsed_s=0.01
        )

    def healthz(self) -> Health:
        return Health(status="ok")

    def close(self) -> None:
        pass


#: The grasp transform the scripted executor reports for whatever it grasps: the object 2 cm beyond the fingertips.
SCRIPTED_GRASP = Pose(position=(0.0, 0.0, 0.02), orientation=(1.0, 0.0, 0.0, 0.0))


class ScriptedExecutorClient:
    """Keeps object poses; a new step consumes the next outcome (None: success, an ErrorCode: that failure).

    On success the acted object moves to the sub-goal. A repeated ``step_id`` returns the stored
    feedback and moves nothing, as the real executor does. A successful grasp holds the object with
    :data:`SCRIPTED_GRASP` as its grasp transform (reported by observations and states) until a release.
    """

    def __init__(self, scene: SceneSpec, outcomes: list[ErrorCode | None] | None = None) -> None:
        self.scene = scene
        self.outcomes = list(outcomes or [])
        self.poses = {o.name: o.pose for o in scene.objects}
        self.episodes: list[EpisodeCreate] = []
        self.deleted: list[str] = []
        self.step_calls: list[StepRequest] = []
        self.executed: dict[str, ExecutionFeedback] = {}
        self.observations = 0
        self.states = 0
        self.held: HeldObject | None = None

    def create_episode(self, request: EpisodeCreate) -> EpisodeInfo:
        self.episodes.append(request)
        return EpisodeInfo(episode_id=request.episode_id, steps_executed=len(self.executed), sim_time_s=0.0)

    def state(self, episode_id: str) -> EpisodeState:
        self.states += 1
        return EpisodeState(
            episode_id=episode_id,
            steps_executed=len(self.executed),
            sim_time_s=0.0,
            object_poses=dict(self.poses),
            held=self.held,
            description=self.description(),
        )

    def description(self) -> SceneDescription:
        target = self.scene.target
        return SceneDescription(
            text="a box on a table",
            bodies=[],
            table_top_z=0.0,
            table_bounds=(0.0, 1.0, -0.6, 0.6),
            target_object=target.object,
            target_pose=target.pose,
            gripper_max_aperture_m=0.08,
        )

    def observation(self, episode_id: str, *, depth: bool = False) -> Observation:
        self.observations += 1
        camera = CameraInfo(
            intrinsics=CameraIntrinsics(),
            extrinsics=self.scene.camera.extrinsics,
            view_matrix=[1.0 if i % 5 == 0 else 0.0 for i in range(16)],
            projection_matrix=[1.0 if i % 5 == 0 else 0.0 for i in range(16)],
        )
        return Observation(
            rgb=png(), camera=camera, object_poses=dict(self.poses), description=self.description(), held=self.held
        )

    def step(self, episode_id: str, request: StepRequest) -> ExecutionFeedback:
        self.step_calls.append(request)
        if request.step_id in self.executed:
            return self.executed[request.step_id]
        outcome = self.outcomes.pop(0) if self.outcomes else None
        name = request.step.object
        if outcome is None:
            if name is not None and request.subgoal is not None:
                self.poses[name] = request.subgoal
            if request.step.primitive is Primitive.grasp and name is not None:
                self.held = HeldObject(object=name, in_hand=SCRIPTED_GRASP)
            elif request.step.primitive is Primitive.release:
                self.held = None
            poses = dict(self.poses)
            feedback = ExecutionFeedback(step_id=request.step_id, success=True, object_poses=poses, actions=3)
        else:
            feedback = ExecutionFeedback(
                step_id=request.step_id,
                success=False,
                error=ErrorInfo(code=outcome, message=f"scripted {outcome.value}"),
                object_poses=dict(self.poses),
                actions=1,
            )
        self.executed[request.step_id] = feedback
        return feedback

    def delete_episode(self, episode_id: str) -> None:
        self.deleted.append(episode_id)

    def healthz(self) -> Health:
        return Health(status="ok")

    def close(self) -> None:
        pass


class Harness:
    """An app over fakeredis with an inline queue and scripted clients."""

    def __init__(self, tmp_path: Any, scene: SceneSpec, **kwargs: Any) -> None:
        self.redis = fakeredis.FakeRedis()
        self.queue = InlineQueue()
        self.planner = kwargs.pop("planner", None) or ScriptedPlannerClient()
        self.twin = kwargs.pop("twin", None) or ScriptedTwinClient()
        self.executor = kwargs.pop("executor", None) or ScriptedExecutorClient(scene, kwargs.pop("outcomes", None))
        self.clients = Clients(planner=self.planner, twin=self.twin, executor=self.executor)  # type: ignore[arg-type]
        self.settings = GatewaySettings(
            key_prefix="t",
            artifact_dir=str(tmp_path / "artifacts"),
            max_body_bytes=kwargs.pop("max_body", 64 * 1024),
            **kwargs.pop("settings", {}),
        )
        self.app = create_app(self.settings, redis=self.redis, queue=self.queue, clients=self.clients)
        self.store = self.app.state.store
        self.runner = self.app.state.runner
        self.http = TestClient(self.app)
        self.scene = scene

    def submit(self, spec: dict[str, Any] | None = None, **options: Any) -> str:
        body = {"instruction": "align the box with the target", "scene": {"spec": spec or scene_dict()}}
        if options:
            body["options"] = options
        answer = self.http.post("/v1/tasks", json=body)
        assert answer.status_code == 202, answer.text
        return answer.json()["task_id"]

    def run(self, spec: dict[str, Any] | None = None, **options: Any) -> str:
        task_id = self.submit(spec, **options)
        self.queue.drain()
        return task_id

    def keys(self) -> set[str]:
        return {k.decode() for k in self.redis.keys("*")}


def kinds(h: Harness, task_id: str) -> list[tuple[str, int, int | None, str]]:
    """The task's jobs as (kind, attempt, step, status), in creation order."""
    return [(j.kind.value, j.attempt, j.step_index, j.status.value) for j in h.store.list_jobs(task_id)]
