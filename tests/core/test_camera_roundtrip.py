"""Projection and back-projection agree: pixel -> world -> pixel, and world -> pixel -> world through real depth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptpnp.benchmarks import get
from adaptpnp.benchmarks.common import default_camera, default_top_camera
from adaptpnp.camera import deproject, look_at, pixel_to_world, project
from adaptpnp.contracts.scene import CameraIntrinsics, CameraSpec
from adaptpnp.geometry import quat_to_matrix
from adaptpnp.sim.render import render
from adaptpnp.sim.world import World

TOLERANCE_M = 0.005


def cameras() -> list[CameraSpec]:
    """The benchmark's oblique camera, its top-down one, and oblique ones at other intrinsics and resolutions."""
    wide = CameraIntrinsics(width=640, height=480, fx=520.0, fy=515.0, cx=318.3, cy=241.7)
    small = CameraIntrinsics(width=320, height=240, fx=277.0, fy=277.0, cx=160.0, cy=120.0)
    return [
        default_camera(),
        default_top_camera(),
        CameraSpec(intrinsics=wide, extrinsics=look_at((1.3, 0.4, 0.9), (0.5, 0.0, 0.0))),
        CameraSpec(intrinsics=small, extrinsics=look_at((0.2, -0.7, 1.1), (0.55, 0.05, 0.0))),
    ]


CAMERA_IDS = ["benchmark", "top-down", "oblique-640", "oblique-320"]


@pytest.mark.parametrize("camera", cameras(), ids=CAMERA_IDS)
def test_pixel_to_world_to_pixel_round_trip(camera: CameraSpec) -> None:
    rng = np.random.default_rng(3)
    k = camera.intrinsics
    for _ in range(200):
        u, v = rng.uniform(0, k.width - 1), rng.uniform(0, k.height - 1)
        depth = rng.uniform(0.3, 2.5)
        point = deproject(u, v, depth, camera)
        pu, pv, pd = project(point, camera)[0]
        assert abs(pu - u) < 1e-6 and abs(pv - v) < 1e-6 and abs(pd - depth) < 1e-9
        # world -> pixel -> world again: the same point within far less than 5 mm
        assert np.linalg.norm(deproject(pu, pv, pd, camera) - point) < 1e-9


def _plane_depth(camera: CameraSpec, z: float = 0.0) -> np.ndarray:
    """Depth image (camera z) of the plane world z = ``z``, analytically."""
    k = camera.intrinsics
    u, v = np.meshgrid(np.arange(k.width), np.arange(k.height))
    rays = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u, dtype=float)], axis=-1)
    rot = quat_to_matrix(camera.extrinsics.orientation)
    eye = np.asarray(camera.extrinsics.position)
    world_dz = rays @ rot.T[:, 2]  # world z component of each ray per unit camera depth
    return ((z - eye[2]) / world_dz).astype(np.float32)


@pytest.mark.parametrize("camera", cameras(), ids=CAMERA_IDS)
def test_world_to_pixel_to_world_through_a_depth_image(camera: CameraSpec) -> None:
    depth = _plane_depth(camera)
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(200):
        point = np.array([rng.uniform(0.1, 0.9), rng.uniform(-0.4, 0.4), 0.0])
        u, v, _ = project(point, camera)[0]
        k = camera.intrinsics
        if not (0 <= u <= k.width - 1 and 0 <= v <= k.height - 1):
            continue
        worst = max(worst, float(np.linalg.norm(pixel_to_world(u, v, depth, camera) - point)))
    assert worst < TOLERANCE_M


@pytest.fixture(scope="module", params=["benchmark camera", "top camera", "oblique camera"])
def box_scene(request):  # type: ignore[no-untyped-def]
    spec = get("box").make_scene(2)
    if request.param == "top camera":
        spec = spec.model_copy(update={"camera": spec.top_camera})
    if request.param == "oblique camera":
        spec = spec.model_copy(update={"camera": cameras()[3]})
    with World(spec) as world:
        rgb, depth, _ = render(world.client, spec.camera)
    return spec, rgb, depth


def _top_face_points(spec, n: int = 5) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Points on the box's upward face (inner 80 %), from its spec pose and size."""
    box = spec.objects[0]
    rot = quat_to_matrix(box.pose.orientation)
    up = int(np.argmax(np.abs(rot[2, :])))  # the body axis most aligned with world z
    a, b = [i for i in range(3) if i != up]
    centre = np.asarray(box.pose.position) + np.sign(rot[2, up]) * rot[:, up] * box.size[up] / 2
    pts = []
    for s in np.linspace(-0.4, 0.4, n):
        for t in np.linspace(-0.4, 0.4, n):
            pts.append(centre + s * box.size[a] * rot[:, a] + t * box.size[b] * rot[:, b])
    return np.array(pts)


def test_rendered_depth_back_projects_onto_the_table_and_the_box_top(box_scene) -> None:  # type: ignore[no-untyped-def]
    spec, _, depth = box_scene
    camera = spec.camera
    box = spec.objects[0]
    # table-top points away from the box
    table = [np.array([x, y, 0.0]) for x in np.linspace(0.05, 0.95, 7) for y in np.linspace(-0.55, 0.55, 7)]
    table = [p for p in table if math.dist(p[:2], box.pose.position[:2]) > 0.15]
    top = list(_top_face_points(spec))
    assert len(table) > 30 and len(top) == 25
    errors = {}
    for name, points in (("table", table), ("box top", top)):
        worst, seen = 0.0, 0
        k = camera.intrinsics
        for point in points:
            u, v, _ = project(point, camera)[0]
            if not (0 <= u <= k.width - 1 and 0 <= v <= k.height - 1):
                continue  # the oblique camera does not see the whole table
            worst = max(worst, float(np.linalg.norm(pixel_to_world(u, v, depth, camera) - point)))
            seen += 1
        assert seen >= min(len(points), 20), name
        errors[name] = worst
    if spec.camera.intrinsics.width == 640:  # the benchmark's cameras: half as large pixels as 320 x 240
        assert errors["table"] < TOLERANCE_M and errors["box top"] < TOLERANCE_M, errors
    else:
        # pixel_to_world reads the depth of the nearest pixel: seen obliquely, the surface's depth changes by a few
        # mm across half a pixel (the gateway interpolates the depth and gets under 5 mm here too)
        assert errors["table"] < 2 * TOLERANCE_M and errors["box top"] < 2 * TOLERANCE_M, errors
    # the box top is really the box: it stands above the table in the depth image
    assert top[0][2] > 0.01


def test_rendered_depth_pixel_to_world_to_pixel(box_scene) -> None:  # type: ignore[no-untyped-def]
    spec, _, depth = box_scene
    camera = spec.camera
    k = camera.intrinsics
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(300):
        u, v = rng.uniform(0, k.width - 1), rng.uniform(0, k.height - 1)
        try:
            point = pixel_to_world(u, v, depth, camera)
        except ValueError:
            continue  # background
        pu, pv, _ = project(point, camera)[0]
        assert math.hypot(pu - u, pv - v) < 1e-3
        checked += 1
    assert checked > 90  # the oblique views see the sky above the table's far edge: a third of them at least


def test_background_and_outside_pixels_are_refused(box_scene) -> None:  # type: ignore[no-untyped-def]
    spec, _, depth = box_scene
    camera = spec.camera
    k = camera.intrinsics
    # beyond the table the camera sees nothing: no depth there
    background = np.argwhere(depth >= k.far * 0.999)
    assert len(background) > 100
    for v, u in background[:: max(1, len(background) // 20)]:
        with pytest.raises(ValueError, match="no depth"):
            pixel_to_world(float(u), float(v), depth, camera)
    with pytest.raises(ValueError, match="outside"):
        pixel_to_world(k.width + 3, 10, depth, camera)
