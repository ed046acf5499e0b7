"""The twin's sub-goal candidates for a mesh object rest on its computed stable poses (trimesh), at its contact
shape's height: push keeps the pose it rests in, moveto places a held mesh on its most probable poses, rotate
turns it onto its other poses; settled in pybullet, they are feasible."""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

import numpy as np
import pytest

from adaptpnp.assets import nearest_resting, resting_height, resting_poses
from adaptpnp.contracts import PlanStep, Pose, SampleRequest, SceneSpec
from adaptpnp.geometry import quat_from_axis_angle, quat_multiply, up_in_body
from adaptpnp_cli.mesh_scenes import mesh_scene
from services.twin.generators import generate
from services.twin.moveto_sampler import MESH_RESTS
from services.twin.pipeline import evaluate_all
from services.twin.world_cache import WorldCache


def scene(asset: str, seed: int = 1) -> SceneSpec:
    return SceneSpec.model_validate(mesh_scene(asset, seed)["scene"]["spec"])


def request(spec: SceneSpec, primitive: str, **fields: Any) -> SampleRequest:
    name = spec.objects[0].name
    assert spec.target.pose is not None
    base: dict[str, Any] = {
        "scene": spec,
        "step": PlanStep(primitive=primitive, object=name, params={"place": "target"}),
        "anchor": spec.target.pose.position,
        "n_candidates": 24,
        "chunk_size": 24,
        "render": False,
        "seed": 5,
    }
    base.update(fields)
    return SampleRequest(**base)


def feasible(req: SampleRequest) -> tuple[list, Counter]:
    ev = evaluate_all(req)
    return [o for o in ev.outcomes if o.pose is not None], Counter(o.reason for o in ev.outcomes if o.pose is None)


@pytest.mark.parametrize("asset", ["duck", "teddy"])
def test_push_candidates_keep_the_resting_pose_at_the_contact_height(asset: str) -> None:
    spec = scene(asset)
    obj = spec.objects[0]
    assert obj.mesh is not None
    cands = generate(request(spec, "push"), range(24))
    for c in cands:
        assert nearest_resting(obj.mesh, c.orientation)[0] < 1.0
        assert c.position[2] == pytest.approx(resting_height(obj.mesh, obj.pose.orientation), abs=1e-9)
    ok, rejected = feasible(request(spec, "push"))
    assert len(ok) >= 20, rejected  # the bounding box put a lying duck 1-2 mm into the table: all interpenetrating


def test_moveto_places_a_held_mesh_on_its_most_probable_resting_poses() -> None:
    spec = scene("duck")
    obj = spec.objects[0]
    assert obj.mesh is not None
    held = Pose(
        position=(0.45, 0.0, 0.25),
        orientation=tuple(quat_multiply(quat_from_axis_angle((1.0, 0.0, 0.0), math.radians(50)), obj.pose.orientation)),
    )
    req = request(spec, "moveto", object_poses={obj.name: held}, anchor=(0.5, 0.1, 0.0), anchor_yaw=0.3)
    cands = generate(req, range(24))
    rests = resting_poses(obj.mesh)[:MESH_RESTS]
    used = Counter(
        min(range(len(rests)), key=lambda i: -float(np.dot(rests[i].up(), up_in_body(c.orientation)))) for c in cands
    )
    assert set(used) == set(range(MESH_RESTS))
    for c in cands:
        angle, rest = nearest_resting(obj.mesh, c.orientation)
        assert angle < 1.0 and c.position[2] == pytest.approx(rest.height, abs=1e-6)
    ok, rejected = feasible(req)
    assert len(ok) >= 20, rejected


def test_rotate_turns_a_mesh_onto_its_other_resting_poses() -> None:
    spec = scene("bunny")
    obj = spec.objects[0]
    assert obj.mesh is not None
    now = nearest_resting(obj.mesh, obj.pose.orientation)[1]
    req = request(spec, "rotate", anchor=obj.pose.position)
    cands = generate(req, range(24))
    others = [r for r in resting_poses(obj.mesh) if float(np.dot(r.up(), now.up())) < math.cos(math.radians(10))]
    assert len(others) >= 3
    for c in cands:
        angle, rest = nearest_resting(obj.mesh, c.orientation)
        assert angle < 1.0 and rest != now
    ok, rejected = feasible(req)
    assert len(ok) >= 12, rejected


def test_mesh_worlds_are_cached_like_any_scene() -> None:
    cache = WorldCache(2)
    spec = scene("duck")
    assert cache.get(spec) is cache.get(spec)


@pytest.mark.parametrize("asset", ["bunny", "duck", "teddy"])
def test_moveto_to_a_target_pose_samples_about_that_pose_whatever_axis_stands_up(asset: str) -> None:
    """Lying on their likeliest resting poses these meshes have the body x axis near vertical, where the gateway's
    anchor_yaw (the x axis's heading) is arbitrary: the candidates still turn about the target pose itself."""
    from adaptpnp.geometry import quat_angle, yaw_of

    body = mesh_scene(asset, 2, rest=0)
    spec = SceneSpec.model_validate(body["scene"]["spec"])
    target = spec.target.pose
    assert target is not None
    req = request(spec, "moveto", anchor_pose=target, anchor_yaw=yaw_of(target.orientation))
    cands = generate(req, range(24))
    assert quat_angle(cands[0].orientation, target.orientation) < 1e-6
    assert max(math.degrees(quat_angle(c.orientation, target.orientation)) for c in cands) <= 5.0 + 1e-6
