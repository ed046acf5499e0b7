"""Mesh objects: inline OBJ/STL/GLB, stable resting poses (trimesh) used by the validation, hull overlap checks and
the pybullet world built from a mesh spec."""

from __future__ import annotations

import base64
import copy
import math
from typing import Any

import numpy as np
import pybullet as p
import pytest
import trimesh
from pydantic import ValidationError

from adaptpnp.assets import (
    MeshError,
    convex_depth,
    mesh_files,
    nearest_resting,
    resting_height,
    resting_poses,
)
from adaptpnp.contracts import SceneSpec
from adaptpnp.contracts.jobs import CustomScene
from adaptpnp.contracts.scene import MeshSpec
from adaptpnp.geometry import quat_from_axis_angle, quat_to_matrix
from adaptpnp.sim.world import World
from adaptpnp_cli.mesh_scenes import mesh_scene


def l_prism() -> trimesh.Trimesh:
    """An L-shaped prism (not convex): 10 x 6 cm footprint, 3 cm thick, a 5 x 3 cm notch cut out of one corner."""
    long = trimesh.creation.box(extents=(0.10, 0.03, 0.03))
    long.apply_translation((0.05, 0.015, 0.015))
    short = trimesh.creation.box(extents=(0.05, 0.03, 0.03))
    short.apply_translation((0.025, 0.045, 0.015))
    return trimesh.util.concatenate([long, short])


def inline(fmt: str, encoding: str = "base64") -> dict[str, Any]:
    raw = l_prism().export(file_type=fmt)
    raw = raw if isinstance(raw, bytes) else raw.encode()
    data = base64.b64encode(raw).decode() if encoding == "base64" else raw.decode()
    return {"data": data, "format": fmt, "encoding": encoding}


def scene_with(mesh: dict[str, Any], position: list[float], orientation: list[float] | None = None) -> dict:
    m = MeshSpec.model_validate(mesh)
    size = [float(e) for e in m.load().extents]
    q = orientation or [0.0, 0.0, 0.0, 1.0]
    return {
        "name": "mesh-check",
        "objects": [
            {"name": "thing", "shape": "mesh", "mesh": mesh, "size": size, "mass": 0.2,
             "pose": {"position": position, "orientation": q}},
        ],
        "camera": {"extrinsics": {"position": [0.5, 0.0, 1.2], "orientation": [1, 0, 0, 0]}},
        "target": {"object": "thing", "pose": {"position": [0.5, 0.1, position[2]], "orientation": q}},
    }  # fmt: skip


@pytest.mark.parametrize("fmt,encoding", [("obj", "text"), ("obj", "base64"), ("stl", "base64"), ("glb", "base64")])
def test_inline_mesh_files_load_as_the_same_mesh(fmt: str, encoding: str) -> None:
    m = MeshSpec.model_validate(inline(fmt, encoding))
    assert m.data is None and m.vertices is not None and m.faces is not None  # decoded at validation
    mesh = m.load()
    assert mesh.extents == pytest.approx([0.10, 0.06, 0.03], abs=1e-6)
    assert mesh.volume == pytest.approx(l_prism().volume, rel=1e-6)
    # pybullet reads OBJ only: the derived files are OBJ, and pybullet loads them
    visual, collision = mesh_files(m.asset, m.vertices, m.faces, m.scale)
    assert visual.endswith(".obj") and collision.endswith(".obj")
    cid = p.connect(p.DIRECT)
    try:
        assert p.createCollisionShape(p.GEOM_MESH, fileName=collision, physicsClientId=cid) >= 0
        assert p.createVisualShape(p.GEOM_MESH, fileName=visual, physicsClientId=cid) >= 0
    finally:
        p.disconnect(cid)


def test_bad_inline_mesh_data_is_a_clear_error() -> None:
    with pytest.raises(ValidationError, match="GLB file is binary"):
        MeshSpec.model_validate({"data": "solid x", "format": "glb", "encoding": "text"})
    with pytest.raises(ValidationError, match="not valid base64"):
        MeshSpec.model_validate({"data": "%%%", "format": "stl"})
    with pytest.raises(ValidationError, match="needs its 'format'"):
        MeshSpec.model_validate({"data": "abc"})
    with pytest.raises(ValidationError, match="exactly one of"):
        MeshSpec.model_validate({**inline("obj", "text"), "asset": "duck"})


def test_stable_poses_of_a_box_mesh_are_its_six_faces() -> None:
    box = trimesh.creation.box(extents=(0.10, 0.06, 0.04))
    m = MeshSpec(vertices=box.vertices.tolist(), faces=box.faces.tolist())
    rests = resting_poses(m)
    assert len(rests) == 6 and min(r.tip_deg for r in rests) == pytest.approx(math.degrees(math.atan(2 / 5)), abs=0.1)
    heights = sorted(round(r.height, 4) for r in rests)
    assert heights == pytest.approx([0.02, 0.02, 0.03, 0.03, 0.05, 0.05], abs=2e-4)
    assert rests[0].height == pytest.approx(0.02, abs=2e-4)  # most probable: on a broad face
    assert sum(r.probability for r in rests) == pytest.approx(1.0, abs=1e-6)
    # lying flat is a resting pose; 30 degrees tilted is not
    assert nearest_resting(m, (0.0, 0.0, 0.0, 1.0))[0] < 1.0
    assert nearest_resting(m, quat_from_axis_angle((1.0, 0.0, 0.0), math.radians(30)))[0] == pytest.approx(30, abs=1)


def test_the_duck_rests_upright_and_the_teddy_does_not_stand_as_modelled() -> None:
    duck, teddy = MeshSpec(asset="duck"), MeshSpec(asset="teddy")
    angle, rest = nearest_resting(duck, (0.0, 0.0, 0.0, 1.0))
    assert angle < 1.0
    assert rest.height == pytest.approx(resting_height(duck, (0.0, 0.0, 0.0, 1.0)))
    # the teddy modelled 'upright' is 10 degrees off its nearest resting pose: in pybullet it topples
    assert nearest_resting(teddy, (0.0, 0.0, 0.0, 1.0))[0] > 5.0


@pytest.mark.parametrize("asset", ["duck", "bunny", "stone", "teddy"])
def test_a_mesh_placed_in_a_stable_pose_stays_there_in_pybullet(asset: str) -> None:
    """The computed resting poses and heights are what pybullet does: no drop, no topple (every pose kept)."""
    m = MeshSpec(asset=asset)
    rests = resting_poses(m)
    assert len(rests) >= 2
    for rest in rests:
        body = scene_with({"asset": asset}, [0.5, -0.1, rest.height], list(rest.orientation))
        with World(SceneSpec.model_validate(body)) as world:
            world.step(1)
            assert world.get_pose("thing").position[2] == pytest.approx(rest.height, abs=0.0015)  # no penetration
            assert world.settle(max_steps=960)
            pose = world.get_pose("thing")
            tilt = math.degrees(math.acos(np.clip(quat_to_matrix(pose.orientation)[2, :] @ rest.up(), -1, 1)))
            assert tilt < 5.0, (asset, rest)


def test_a_mesh_that_cannot_rest_as_described_is_refused_with_its_stable_poses() -> None:
    spec = mesh_scene("duck", 3)["scene"]["spec"]
    tilted = copy.deepcopy(spec)
    q = quat_from_axis_angle((1.0, 0.0, 0.0), math.radians(45))
    tilted["objects"][0]["pose"]["orientation"] = list(q)
    tilted["objects"][0]["pose"]["position"][2] = resting_height(MeshSpec(asset="duck"), q) + 0.001
    SceneSpec.model_validate(tilted)  # a mid-episode spec may hold it so (in the gripper)
    with pytest.raises(ValidationError) as info:
        CustomScene.model_validate({"spec": tilted})
    msg = str(info.value)
    assert "'duck' (a mesh) stands on the table in an orientation it cannot rest in" in msg
    assert "45 deg" in msg and "above the table" in msg
    # the target pose too
    bad_target = copy.deepcopy(spec)
    bad_target["target"]["pose"]["orientation"] = list(q)
    bad_target["target"]["pose"]["position"][2] = resting_height(MeshSpec(asset="duck"), q) + 0.001
    with pytest.raises(ValidationError, match="target pose of 'duck'"):
        CustomScene.model_validate({"spec": bad_target})
    # dropped from above the table it is not checked: it settles
    dropped = copy.deepcopy(tilted)
    dropped["objects"][0]["pose"]["position"][2] += 0.05
    CustomScene.model_validate({"spec": dropped})
    CustomScene.model_validate({"spec": spec})


def test_overlap_checks_use_the_mesh_hull_not_its_bounding_box() -> None:
    """The L's notch is empty, but its convex hull covers part of it; a box standing beyond the hull is fine
    though it is inside the bounding box."""
    mesh = inline("obj", "text")
    base = scene_with(mesh, [0.5, -0.1, 0.015])
    hull = MeshSpec.model_validate(mesh).load().convex_hull
    # the notch corner (0.05..0.10, 0.03..0.06) in the body frame, centred on the bounding box (0.05, 0.03)
    corner = np.array([0.045, 0.025, 0.0])
    outside = hull.face_normals @ corner - np.einsum("ij,ij->i", hull.face_normals, hull.triangles[:, 0])
    assert outside.max() > 0.005  # the notch's far corner is well outside the hull
    block = {"name": "block", "size": [0.02, 0.02, 0.03], "mass": 0.1,
             "pose": {"position": [0.5 + 0.045, -0.1 + 0.025, 0.015]}}  # fmt: skip
    ok = copy.deepcopy(base)
    ok["objects"].append(block)
    SceneSpec.model_validate(ok)  # inside the bounding box, outside the hull
    bad = copy.deepcopy(base)
    bad["objects"].append({**block, "pose": {"position": [0.5 + 0.01, -0.1, 0.015]}})
    with pytest.raises(ValidationError, match="'thing' and object 'block' overlap"):
        SceneSpec.model_validate(bad)


def test_convex_depth_is_the_separating_axis_overlap() -> None:
    a = np.asarray(trimesh.creation.box(extents=(0.1, 0.1, 0.1)).vertices)
    ex = np.array([1.0, 0.0, 0.0])
    assert convex_depth(a, a + 0.09 * ex) == pytest.approx(0.01)
    assert convex_depth(a, a + 0.12 * ex) == pytest.approx(-0.02)
    turned = a @ quat_to_matrix(quat_from_axis_angle((0, 0, 1), math.pi / 4)).T
    assert convex_depth(a, turned + (0.05 + 0.05 * math.sqrt(2) + 0.01) * ex) == pytest.approx(-0.01)


def test_a_mesh_reaching_into_the_table_is_refused_by_its_hull() -> None:
    m = MeshSpec(asset="duck")
    h = resting_height(m, (0.0, 0.0, 0.0, 1.0))
    SceneSpec.model_validate(scene_with({"asset": "duck"}, [0.5, -0.1, h]))
    with pytest.raises(ValidationError, match=r"into the table|below the table top"):
        SceneSpec.model_validate(scene_with({"asset": "duck"}, [0.5, -0.1, h - 0.01]))


def test_a_shipped_stl_loads_by_name_and_is_written_as_obj() -> None:
    m = MeshSpec(asset="l_finger.stl", scale=1.0)
    mesh = m.load()
    assert len(mesh.faces) > 10 and np.all(mesh.extents > 0.001)
    visual, _ = mesh_files(m.asset, None, None, m.scale)
    assert visual.endswith(".obj")
    assert trimesh.load(visual, force="mesh").extents == pytest.approx(mesh.extents, abs=1e-6)
    with pytest.raises(MeshError, match=r"no mesh asset 'no_such_mesh\.stl'; known: bunny, duck"):
        MeshSpec(asset="no_such_mesh.stl").load()
