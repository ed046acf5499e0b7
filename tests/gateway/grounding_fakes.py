"""Fakes of the grounding and keypoint tests: a rendering executor and a planner that grounds for real.

The planner's grounding is the real planner app (offline backend) over HTTP; the executor renders
real observations (pybullet TinyRenderer: colour, depth, camera, description) of the scripted
poses; the twin is the scripted one, so the anchor it is asked to sample around can be checked.
"""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient
from gateway_fakes import ScriptedExecutorClient, ScriptedPlannerClient, scene_dict

from adaptpnp.benchmarks.common import default_camera, default_top_camera
from adaptpnp.contracts import ErrorCode, JobKind, Observation, PlanSkeleton, PlanStep, SceneDescription, SceneSpec
from adaptpnp.contracts.grounding import GroundRequest, GroundResponse
from adaptpnp.sim.render import describe, observe
from adaptpnp.sim.world import World
from services.common.clients import PlannerClient
from services.planner.app import create_app as create_planner_app

TOLERANCE_M = 0.005


def edge_scene(**overrides: Any) -> dict[str, Any]:
    """The gateway test box, 0.25 m from the table's -y edge, seen by the benchmark's two cameras."""
    cameras = {
        "camera": default_camera().model_dump(mode="json"),
        "top_camera": default_top_camera().model_dump(mode="json"),
    }
    spec = scene_dict(**{**cameras, **overrides})
    spec["objects"][0]["pose"]["position"] = [0.5, -0.35, 0.03]
    return spec


def plan(place: str, primitive: str = "push") -> PlanSkeleton:
    return PlanSkeleton(steps=[PlanStep(primitive=primitive, object="box", params={"place": place})])


class RenderingExecutor(ScriptedExecutorClient):
    """The scripted executor, observing through a real render of its current poses (with depth on request)."""

    def __init__(self, scene: SceneSpec, outcomes: list[ErrorCode | None] | None = None) -> None:
        super().__init__(scene, outcomes)
        self.depth_requests: list[bool] = []

    def description(self) -> SceneDescription:
        with World(self.scene) as world:
            world.set_object_poses(self.poses)
            return describe(world)

    def observation(self, episode_id: str, *, depth: bool = False) -> Observation:
        self.observations += 1
        self.depth_requests.append(depth)
        with World(self.scene) as world:
            world.set_object_poses(self.poses)
            return observe(world, with_depth=depth)


class GroundingPlanner(ScriptedPlannerClient):
    """Scripted plans and choices; grounding by the real planner app over HTTP, or a fixed pixel."""

    def __init__(self, plans: list[PlanSkeleton], pixel: tuple[float, float] | None = None) -> None:
        super().__init__(plans)
        self.pixel = pixel
        self.http = PlannerClient(
            "http://planner", client=TestClient(create_planner_app(), raise_server_exceptions=False)
        )
        self.ground_requests: list[GroundRequest] = []

    def ground(self, request: GroundRequest) -> GroundResponse:
        self.ground_requests.append(request)
        if self.pixel is not None:
            return GroundResponse(place="x", region="a spot picked by hand", pixel=self.pixel, backend="scripted")
        return self.http.ground(request)


def harness(factory, spec: dict[str, Any], planner: GroundingPlanner, outcomes=None):  # type: ignore[no-untyped-def]
    scene = SceneSpec.model_validate(spec)
    return factory(scene, planner=planner, executor=RenderingExecutor(scene, outcomes))


def sample_jobs(h, task_id: str) -> list:  # type: ignore[no-untyped-def]
    return [j for j in h.store.list_jobs(task_id) if j.kind is JobKind.sample]
