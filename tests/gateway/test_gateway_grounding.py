"""The gateway grounds place words: planner ``/v1/ground`` -> pixel -> back-projection through depth -> twin anchor.

The fakes (``grounding_fakes``): the real planner app grounds over HTTP, the executor renders real
observations of the scripted poses, the twin is scripted so the anchor it is asked for can be checked.
Also the back-projection itself (``adaptpnp.camera.back_project``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient
from gateway_fakes import scene_dict
from grounding_fakes import TOLERANCE_M, GroundingPlanner, edge_scene, harness, plan, sample_jobs

from adaptpnp.benchmarks.common import default_camera
from adaptpnp.camera import back_project, look_at, project
from adaptpnp.contracts import ErrorCode, JobKind, PlanSkeleton, PlanStep, SceneSpec, Status
from adaptpnp.contracts.scene import CameraIntrinsics, CameraSpec
from adaptpnp.sim.render import observe
from adaptpnp.sim.world import World
from services.planner.offline.grounding import EDGE_INSET_M


def test_table_edge_is_grounded_back_projected_and_sampled_around(harness_factory) -> None:  # type: ignore[no-untyped-def]
    spec = edge_scene()
    h = harness(harness_factory, spec, GroundingPlanner([plan("nearest table edge")]))
    task_id = h.run(spec, max_replans=0)
    (req,) = h.twin.requests
    # the real offline grounding chose the -y edge point across from the box, 1.5 cm inside the edge
    expected = np.array([0.5, -0.6 + EDGE_INSET_M, 0.0])
    assert np.linalg.norm(np.asarray(req.anchor) - expected) < TOLERANCE_M
    assert req.anchor_yaw is None  # the heading is the object's own
    # the planner saw the image, description and camera, but not the depth image; the executor was asked for depth
    (ground,) = h.planner.ground_requests
    assert ground.observation.depth is None and ground.step.params["place"] == "nearest table edge"
    assert ground.observation.description.target_object == "box"
    assert h.executor.depth_requests.count(True) == 1
    (job,) = sample_jobs(h, task_id)
    g = job.summary["grounding"]
    assert g["place"] == "nearest table edge" and "-y edge" in g["region"] and g["backend"] == "offline"
    u, v, _ = project(expected, SceneSpec.model_validate(spec).camera)[0]
    assert g["pixel"] == pytest.approx([u, v], abs=0.01)
    assert np.linalg.norm(np.asarray(g["backend_anchor"]) - expected) < 1e-6
    assert job.summary["anchor"] == pytest.approx(g["anchor"], abs=1e-4)
    png = Path(h.settings.artifact_dir) / task_id / g["image"]
    assert g["image"] == "attempt0-step0-grounding.png" and png.read_bytes().startswith(b"\x89PNG")
    # the scripted executor moved the box to the edge, which is not its target
    assert h.store.require_task(task_id).error.code is ErrorCode.target_not_met


def test_target_place_is_not_grounded(harness_factory) -> None:  # type: ignore[no-untyped-def]
    spec = edge_scene()
    h = harness(harness_factory, spec, GroundingPlanner([plan("target")]))
    task_id = h.run(spec)
    assert h.planner.ground_requests == [] and h.executor.depth_requests.count(True) == 0
    (req,) = h.twin.requests
    assert req.anchor == tuple(SceneSpec.model_validate(spec).target.pose.position)
    assert "grounding" not in sample_jobs(h, task_id)[0].summary


#: A 10 cm wall across from the gateway test box; the oblique camera looks from +x and cannot see its -x foot.
WALL = {"name": "wall", "size": [0.04, 0.4, 0.1], "pose": {"position": [0.8, -0.35, 0.05], "orientation": [0, 0, 0, 1]}}


def test_a_fixture_is_grounded_at_its_foot_in_the_view_that_sees_it(harness_factory) -> None:  # type: ignore[no-untyped-def]
    wall = WALL
    spec = edge_scene(fixtures=[wall])
    h = harness(harness_factory, spec, GroundingPlanner([plan("wall")]))
    task_id = h.run(spec, max_replans=0)
    (job,) = sample_jobs(h, task_id)
    assert job.summary["grounding"]["view"] == "top", job.summary["grounding"]
    # the wall's -x face is at x = 0.78; the anchor is on the table 1 cm in front of it, across from the box
    (req,) = h.twin.requests
    assert np.linalg.norm(np.asarray(req.anchor) - np.array([0.77, -0.35, 0.0])) < TOLERANCE_M
    # without the top camera no image sees the place: the planner refuses it (invalid_plan), naming what hides it
    one_view = edge_scene(fixtures=[wall], top_camera=None)
    h = harness(harness_factory, one_view, GroundingPlanner([plan("wall")]))
    task_id = h.run(one_view, max_replans=0)
    job = sample_jobs(h, task_id)[0]
    assert job.status is Status.failed and job.error.code is ErrorCode.invalid_plan
    assert "hidden behind 'wall'" in job.error.message and "top_camera" in job.error.message
    assert h.twin.requests == []


def test_the_top_view_back_projects_its_own_depth() -> None:
    spec = SceneSpec.model_validate(edge_scene())
    with World(spec) as world:
        obs = observe(world, with_depth=True)
    assert obs.top is not None and obs.top.depth is not None
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(100):
        point = np.array([rng.uniform(0.05, 0.95), rng.uniform(-0.1, 0.55), 0.0])
        u, v, _ = project(point, spec.top_camera)[0]
        worst = max(worst, float(np.linalg.norm(back_project(obs, (u, v), "top") - point)))
    assert worst < TOLERANCE_M, worst


def test_moveto_and_rotate_steps_are_grounded_too(harness_factory) -> None:  # type: ignore[no-untyped-def]
    spec = edge_scene()
    steps = PlanSkeleton(
        steps=[
            PlanStep(primitive="rotate", object="box", params={"place": "toward target"}),
            PlanStep(primitive="grasp", object="box"),
            PlanStep(primitive="moveto", object="box", params={"place": "nearest table edge"}),
            PlanStep(primitive="release"),
        ]
    )
    h = harness(harness_factory, spec, GroundingPlanner([steps]))
    h.run(spec, max_replans=0)
    assert [r.step.primitive.value for r in h.planner.ground_requests] == ["rotate", "moveto"]
    assert len(h.twin.requests) == 2


def test_a_pixel_on_the_background_fails_the_sample_job_no_feasible_subgoal(harness_factory) -> None:  # type: ignore[no-untyped-def]
    spec = edge_scene()
    # the image's top-left corner looks past the table's far corner: no depth there
    h = harness(harness_factory, spec, GroundingPlanner([plan("nearest table edge")], pixel=(0.0, 0.0)))
    task_id = h.run(spec, max_replans=1)
    job = sample_jobs(h, task_id)[0]
    assert job.status is Status.failed and job.error.code is ErrorCode.no_feasible_subgoal
    assert "no depth" in job.error.message and "nearest table edge" in job.error.message
    assert h.twin.requests == []
    # a reflectable failure: the reflector was asked, then a replan
    assert [j.kind for j in h.store.list_jobs(task_id)][:3] == [JobKind.plan, JobKind.sample, JobKind.reflect]
    assert h.store.require_task(task_id).status is Status.failed


def test_a_pixel_outside_the_image_fails_the_sample_job_invalid_request(harness_factory) -> None:  # type: ignore[no-untyped-def]
    spec = edge_scene()
    h = harness(harness_factory, spec, GroundingPlanner([plan("nearest table edge")], pixel=(900.0, 10.0)))
    task_id = h.run(spec)
    job = sample_jobs(h, task_id)[0]
    assert job.status is Status.failed and job.error.code is ErrorCode.invalid_request
    assert "outside the 640x480 image of the 'scene' view" in job.error.message
    task = h.store.require_task(task_id)
    assert task.status is Status.failed and task.error.code is ErrorCode.invalid_request
    assert h.twin.requests == []


def test_an_unknown_place_word_fails_clearly_with_the_known_words(harness_factory) -> None:  # type: ignore[no-untyped-def]
    spec = edge_scene()
    h = harness(harness_factory, spec, GroundingPlanner([plan("under the sofa")]))
    task_id = h.run(spec, max_replans=0)
    job = sample_jobs(h, task_id)[0]
    assert job.status is Status.failed and job.error.code is ErrorCode.invalid_plan
    for word in ("under the sofa", "nearest table edge", "toward target", "nearest fixture"):
        assert word in job.error.message
    assert h.twin.requests == [] and h.store.require_task(task_id).status is Status.failed


def test_back_projection_interpolates_depth_under_5_mm_for_an_oblique_camera() -> None:
    small = CameraIntrinsics(width=320, height=240, fx=277.0, fy=277.0, cx=160.0, cy=120.0)
    oblique = CameraSpec(intrinsics=small, extrinsics=look_at((0.2, -0.7, 1.1), (0.55, 0.05, 0.0)))
    spec = SceneSpec.model_validate(edge_scene(camera=oblique.model_dump(mode="json")))
    with World(spec) as world:
        obs = observe(world, with_depth=True)
    rng = np.random.default_rng(0)
    worst, seen = 0.0, 0
    for _ in range(300):
        point = np.array([rng.uniform(0.05, 0.95), rng.uniform(-0.1, 0.55), 0.0])
        u, v, _ = project(point, oblique)[0]
        if not (0 <= u <= 319 and 0 <= v <= 239):
            continue
        worst = max(worst, float(np.linalg.norm(back_project(obs, (u, v)) - point)))
        seen += 1
    assert seen > 100 and worst < TOLERANCE_M, worst
    # and the round trip pixel -> world -> pixel
    u, v = 151.3, 87.6
    pu, pv, _ = project(back_project(obs, (u, v)), oblique)[0]
    assert math.hypot(pu - u, pv - v) < 1e-3


def test_back_projection_needs_depth() -> None:
    spec = SceneSpec.model_validate(edge_scene())
    with World(spec) as world:
        obs = observe(world, with_depth=False)
    with pytest.raises(ValueError, match="no depth image"):
        back_project(obs, (100.0, 100.0))


def test_real_twin_samples_an_overhang_at_the_grounded_edge(harness_factory) -> None:  # type: ignore[no-untyped-def]
    """Planner grounding, the real executor's observation (depth) and the real twin, over HTTP in process."""
    from services.common.clients import ExecutorClient, TwinClient
    from services.executor.app import create_app as create_executor_app
    from services.twin.app import create_app as create_twin_app
    from services.twin.settings import TwinSettings

    card = {
        "name": "card",
        "size": [0.15, 0.10, 0.01],
        "mass": 0.1,
        "pose": {"position": [0.5, -0.42, 0.005], "orientation": [0, 0, 0, 1]},
    }
    spec = scene_dict(
        objects=[card],
        camera=default_camera().model_dump(mode="json"),
        target={"object": "card", "pose": {"position": [0.45, 0.1, 0.005], "orientation": [0, 0, 0, 1]}},
    )
    twin = TwinClient("http://twin", client=TestClient(create_twin_app(TwinSettings(mode="inline"))))
    executor = ExecutorClient("http://executor", client=TestClient(create_executor_app()))
    steps = PlanSkeleton(steps=[PlanStep(primitive="push", object="card", params={"place": "nearest table edge"})])
    h = harness_factory(SceneSpec.model_validate(spec), planner=GroundingPlanner([steps]), twin=twin, executor=executor)
    # stop after sampling and selecting: the push itself is the executor's business
    task_id = h.submit(spec, max_replans=0)
    assert h.queue.drain(max_jobs=3) == 3  # plan, sample, select
    (job,) = sample_jobs(h, task_id)
    assert job.status is Status.succeeded, job.error
    anchor = np.asarray(job.summary["anchor"])
    assert np.linalg.norm(anchor - np.array([0.5, -0.6 + EDGE_INSET_M, 0.0])) < TOLERANCE_M
    assert job.summary["n_feasible"] > 0
    for c in job.summary["candidates"]:
        y = c["pose"]["position"][1]
        overhang = (-0.6) - (y - 0.05)  # the card's -y side (half width 5 cm) past the edge at y = -0.6
        assert 0.01 < overhang < 0.05, c
