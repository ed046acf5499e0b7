"""The executor's HTTP routes: status codes, Problem bodies, idempotency and the observation's shape."""

from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient

from adaptpnp.camera import decode_depth, decode_png, project
from adaptpnp.contracts.common import DepthImage, EncodedImage
from services.executor.app import create_app
from services.executor.episodes import EpisodeManager
from services.executor.settings import ExecutorSettings
from tests.executor.executor_scenes import box_scene


@pytest.fixture
def client():
    with TestClient(create_app(ExecutorSettings(max_episodes=2))) as c:
        yield c


def create(client: TestClient, episode_id: str = "task-1", seed: int = 0):
    body = {"episode_id": episode_id, "scene": box_scene(seed).model_dump(mode="json"), "seed": seed}
    return client.post("/v1/episodes", json=body)


def test_settings_read_the_executor_environment(monkeypatch) -> None:
    monkeypatch.setenv("EXECUTOR_PORT", "9103")
    monkeypatch.setenv("EXECUTOR_MAX_EPISODES", "3")
    s = ExecutorSettings()
    assert (s.port, s.max_episodes, s.backend) == (9103, 3, "sim")
    assert ExecutorSettings.model_fields["port"].default == 8003


def test_create_answers_201_then_200_for_the_same_id(client: TestClient) -> None:
    first = create(client)
    assert first.status_code == 201
    assert first.json()["episode_id"] == "task-1" and first.json()["steps_executed"] == 0
    again = create(client)
    assert again.status_code == 200 and again.json()["episode_id"] == "task-1"
    got = client.get("/v1/episodes/task-1")
    assert got.status_code == 200 and got.json()["steps_executed"] == 0


def test_unknown_episodes_are_404_problems(client: TestClient) -> None:
    step = {"step_id": "s", "step": {"primitive": "release"}}
    for method, path, body in (
        ("GET", "/v1/episodes/nope", None),
        ("GET", "/v1/episodes/nope/observation", None),
        ("GET", "/v1/episodes/nope/state", None),
        ("POST", "/v1/episodes/nope/steps", step),
        ("DELETE", "/v1/episodes/nope", None),
    ):
        r = client.request(method, path, json=body)
        assert r.status_code == 404, (method, path)
        problem = r.json()
        assert "nope" in problem["detail"] and problem["code"] == "invalid_request"


def test_observation_has_image_depth_poses_and_camera(client: TestClient) -> None:
    create(client)
    r = client.get("/v1/episodes/task-1/observation", params={"depth": "true"})
    assert r.status_code == 200
    obs = r.json()
    rgb = decode_png(EncodedImage.model_validate(obs["rgb"]))
    assert rgb.shape == (480, 640, 3) and obs["rgb"]["width"] == 640 and obs["rgb"]["height"] == 480
    depth = decode_depth(DepthImage.model_validate(obs["depth"]))
    assert depth.shape == (480, 640)
    # the scene view looks at the table at an angle: the depth at the box top's centre pixel is that point's depth
    spec, box = box_scene(0), obs["object_poses"]["box"]
    top_centre = np.asarray(box["position"]) + np.array([0.0, 0.0, spec.objects[0].size[2] / 2])
    u, v, z = project(top_centre, spec.camera)[0]
    assert abs(float(depth[round(v), round(u)]) - z) < 0.01
    # the top view: a camera 1.24 m above the table; the box top (9 cm high) is nearer than the table
    top = obs["top"]
    assert top["rgb"]["width"] == 640 and top["camera"]["extrinsics"] == spec.top_camera.extrinsics.model_dump(
        mode="json"
    )
    top_depth = decode_depth(DepthImage.model_validate(top["depth"]))
    assert np.all(np.isfinite(top_depth))
    assert 1.15 < float(np.median(top_depth)) < 1.3
    assert float(top_depth.min()) < 1.22
    assert set(obs["object_poses"]) == {"box"}
    assert len(obs["camera"]["view_matrix"]) == 16 and len(obs["camera"]["projection_matrix"]) == 16
    assert obs["description"]["target_object"] == "box"
    no_depth = client.get("/v1/episodes/task-1/observation", params={"depth": "false"}).json()
    assert no_depth["depth"] is None


def test_state_reads_what_the_observation_reads_without_rendering(client: TestClient, monkeypatch) -> None:
    create(client)
    obs = client.get("/v1/episodes/task-1/observation", params={"depth": "false"}).json()

    def no_render(*_: object, **__: object) -> None:
        raise AssertionError("the state endpoint rendered an image")

    monkeypatch.setattr("adaptpnp.sim.render.render", no_render)
    r = client.get("/v1/episodes/task-1/state")
    assert r.status_code == 200, r.text
    state = r.json()
    assert state["episode_id"] == "task-1" and state["steps_executed"] == 0
    assert state["object_poses"] == obs["object_poses"] and state["held"] is None
    assert state["description"] == obs["description"] and state["sim_time_s"] == obs["sim_time_s"]
    assert "rgb" not in state and "depth" not in state


def test_steps_are_idempotent_over_http(client: TestClient) -> None:
    spec = box_scene(1)
    create(client, "task-2", 1)
    pose = spec.objects[0].pose
    x, y, z = pose.position
    goal = {"position": [x + 0.04, y, z], "orientation": list(pose.orientation)}
    body = {"step_id": "job-7", "step": {"primitive": "push", "object": "box"}, "subgoal": goal}
    first = client.post("/v1/episodes/task-2/steps", json=body)
    assert first.status_code == 200 and first.json()["success"] is True
    second = client.post("/v1/episodes/task-2/steps", json=body)
    assert second.status_code == 200 and second.json() == first.json()
    assert client.get("/v1/episodes/task-2").json()["steps_executed"] == 1


def test_a_failed_skill_is_a_200_with_its_error_code(client: TestClient) -> None:
    create(client)
    body = {"step_id": "g1", "step": {"primitive": "grasp", "object": "box"}}
    r = client.post("/v1/episodes/task-1/steps", json=body)
    assert r.status_code == 200
    fb = r.json()
    assert fb["success"] is False and fb["error"]["code"] == "no_grasp_found"
    assert "box" in fb["object_poses"]


def test_request_errors_are_422(client: TestClient) -> None:
    create(client)
    target = box_scene(0).target.pose.model_dump(mode="json")
    unknown = {"step_id": "a", "step": {"primitive": "push", "object": "ghost"}, "subgoal": target}
    r = client.post("/v1/episodes/task-1/steps", json=unknown)
    assert r.status_code == 422 and "ghost" in r.json()["detail"]
    for primitive in ("push", "moveto"):
        body = {"step_id": "b", "step": {"primitive": primitive, "object": "box"}}
        r = client.post("/v1/episodes/task-1/steps", json=body)
        assert r.status_code == 422 and "sub-goal" in r.json()["detail"]
    r = client.post("/v1/episodes/task-1/steps", json={"step_id": "bad id!", "step": {"primitive": "release"}})
    assert r.status_code == 422
    r = client.post("/v1/episodes", json={"episode_id": "x", "scene": {"objects": []}})
    assert r.status_code == 422
    assert client.get("/v1/episodes/task-1").json()["steps_executed"] == 0, "rejected steps are not recorded"


def test_delete_answers_204_and_forgets(client: TestClient) -> None:
    create(client)
    assert client.delete("/v1/episodes/task-1").status_code == 204
    assert client.get("/v1/episodes/task-1").status_code == 404


def test_health_and_readiness(client: TestClient) -> None:
    assert client.get("/healthz").json()["status"] == "ok"
    ready = client.get("/readyz")
    assert ready.status_code == 200 and ready.json()["checks"]["pybullet"] == "ok"


def test_an_injected_manager_is_used_and_left_open() -> None:
    manager = EpisodeManager(max_episodes=1)
    try:
        with TestClient(create_app(manager=manager)) as c:
            assert create(c).status_code == 201
        assert manager.ids() == ["task-1"], "the app does not close a manager it does not own"
    finally:
        manager.close()
