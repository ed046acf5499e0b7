"""Mesh objects end to end through the API (embedded stack, offline planner): seeded mesh scenes
(:mod:`adaptpnp_cli.mesh_scenes`: the Box table, the mesh in a computed resting pose, a generated target pose)
submitted as ``POST /v1/tasks`` bodies. Shipped assets the gripper can hold (duck, bunny) are grasped and placed;
ones too flat and wide to grasp (the stone, an inline GLB hexagonal slab) are pushed. Each asserts the task's
success criterion (3 cm, 10 degrees) and the plan that reached it."""

from __future__ import annotations

import base64
import math
from collections.abc import Iterator
from typing import Any

import pytest
import trimesh

from adaptpnp.assets import resting_height
from adaptpnp.contracts import SceneSpec
from adaptpnp.contracts.scene import MeshSpec
from adaptpnp.geometry import quat_from_axis_angle, symmetric_orientation_error
from adaptpnp_cli.mesh_scenes import mesh_scene

pytestmark = pytest.mark.slow

GRASP_AND_PLACE = ["grasp", "moveto", "release"]


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    from adaptpnp_cli.embedded import EmbeddedStack

    with EmbeddedStack(tmp_path_factory.mktemp("mesh-artifacts"), planner_backend="offline") as s:
        yield s


def hexagon_glb() -> dict[str, Any]:
    """An inline GLB: a hexagonal slab 13 cm across the corners, 4 cm thick (too wide and flat to grasp)."""
    slab = trimesh.creation.cylinder(radius=0.065, height=0.04, sections=6)
    return {"data": base64.b64encode(slab.export(file_type="glb")).decode(), "format": "glb"}


def run(stack: Any, body: dict[str, Any]) -> tuple[Any, list[list[str]]]:
    task = stack.run(stack.submit(body))
    plans = [j.summary.get("plan", []) for j in stack.jobs(task.id) if j.kind.value == "plan"]
    return task, [[step.split("(")[0] for step in plan] for plan in plans]


def check_success(task: Any, body: dict[str, Any]) -> None:
    """The result's success and errors, and the criterion itself on the final pose the task reports."""
    r = task.result
    assert r is not None and r.success, r.message if r else task.error
    spec = SceneSpec.model_validate(body["scene"]["spec"])
    tol = spec.target.tolerances
    assert r.position_error_m is not None and r.position_error_m <= tol.position_m
    assert r.orientation_error_deg is not None and r.orientation_error_deg <= tol.orientation_deg
    assert spec.target.pose is not None
    obj = spec.objects[0]
    assert obj.mesh is not None and obj.symmetries() == [(0.0, 0.0, 0.0, 1.0)]  # a mesh: no symmetry to hide in
    assert symmetric_orientation_error(obj.pose.orientation, spec.target.pose.orientation, obj.symmetries()) > 0.05


@pytest.mark.parametrize("asset,seed", [("duck", 1), ("bunny", 2)])
def test_a_graspable_mesh_is_grasped_and_placed_at_a_generated_target(stack: Any, asset: str, seed: int) -> None:
    body = mesh_scene(asset, seed)
    task, plans = run(stack, body)
    check_success(task, body)
    assert plans[-1] == GRASP_AND_PLACE and task.result.replans == 0


@pytest.mark.parametrize("mesh,seed", [("stone", 0), ("hexagon", 1)])
def test_a_flat_wide_mesh_is_pushed_to_a_generated_target(stack: Any, mesh: str, seed: int) -> None:
    body = mesh_scene(hexagon_glb(), seed, name="hexagon") if mesh == "hexagon" else mesh_scene(mesh, seed)
    task, plans = run(stack, body)
    check_success(task, body)
    assert plans[0] == GRASP_AND_PLACE  # the offline planner tries a grasp first, finds none, and pushes
    assert plans[-1] == ["push"]


def test_a_mesh_off_its_resting_poses_is_a_422_through_the_api(stack: Any) -> None:
    body = mesh_scene("duck", 4)
    obj = body["scene"]["spec"]["objects"][0]
    q = quat_from_axis_angle((1.0, 0.0, 0.0), math.radians(45))
    obj["pose"]["orientation"] = list(q)
    obj["pose"]["position"][2] = resting_height(MeshSpec(asset="duck"), q) + 0.002  # on the table, tipped 45 deg
    resp = stack.http.post("/v1/tasks", json=body)
    assert resp.status_code == 422, resp.text
    assert "'duck' (a mesh) stands on the table in an orientation it cannot rest in" in resp.text
    assert "45 deg from the nearest of its stable resting poses" in resp.text
