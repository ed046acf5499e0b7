"""Pinhole camera math (numpy; PIL for PNG): OpenCV intrinsics and extrinsics, OpenGL matrices, projection,
back-projection of a pixel through a depth image, and the image codecs of the contracts.

Conventions:
- Extrinsics are the camera-to-world pose in the OpenCV camera frame (x right, y down, z forward).
- Pixel centres are at integer coordinates (u right, v down), as in OpenCV.
- Depth is the distance along the optical axis (camera z), metres.
- The OpenGL view and projection matrices are flattened column-major, pybullet's layout.
"""

from __future__ import annotations

import base64
import io
import math
from collections.abc import Callable, Sequence

import numpy as np

from adaptpnp.contracts.common import DepthImage, EncodedImage, Pose
from adaptpnp.contracts.observation import Observation, ViewName, camera_spec, view_of
from adaptpnp.contracts.scene import CameraIntrinsics, CameraSpec
from adaptpnp.geometry import matrix_to_quat, quat_from_yaw, quat_to_matrix, rotate

_CV_TO_GL = np.diag([1.0, -1.0, -1.0])


def look_at(eye: Sequence[float], target: Sequence[float], up: Sequence[float] = (0.0, 0.0, 1.0)) -> Pose:
    """Camera-to-world pose (OpenCV frame) of a camera at ``eye`` looking at ``target``.

    ``up`` is the world direction that should appear towards the top of the image.
    """
    eye_v = np.asarray(eye, dtype=float)
    z = np.asarray(target, dtype=float) - eye_v
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, dtype=float))
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("camera 'up' is parallel to the viewing direction; pick another up vector")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    rot = np.stack([x, y, z], axis=1)
    return Pose(position=tuple(eye_v.tolist()), orientation=matrix_to_quat(rot))


def intrinsics_for(
    width: int, height: int, hfov_deg: float = 60.0, near: float = 0.05, far: float = 5.0
) -> CameraIntrinsics:
    """Square-pixel intrinsics of a ``width`` x ``height`` image with a horizontal field of view, centred."""
    fx = (width / 2) / math.tan(math.radians(hfov_deg) / 2)
    return CameraIntrinsics(
        width=width, height=height, fx=fx, fy=fx, cx=(width - 1) / 2, cy=(height - 1) / 2, near=near, far=far
    )


#: Share of the image width/height kept free at each border when a camera is fitted to a workspace.
FIT_MARGIN = 0.03


def _fits(camera: CameraSpec, points: np.ndarray) -> bool:
    k = camera.intrinsics
    uvz = project(points, camera)
    mu, mv = FIT_MARGIN * k.width, FIT_MARGIN * k.height
    return bool(
        np.all(uvz[:, 2] > k.near)
        and np.all((uvz[:, 0] >= mu) & (uvz[:, 0] <= k.width - 1 - mu))
        and np.all((uvz[:, 1] >= mv) & (uvz[:, 1] <= k.height - 1 - mv))
    )


def _workspace_points(bounds: tuple[float, float, float, float], top_z: float, headroom: float) -> np.ndarray:
    x0, x1, y0, y1 = bounds
    corners = [(x, y) for x in (x0, x1) for y in (y0, y1)]
    return np.array([(x, y, z) for x, y in corners for z in (top_z, top_z + headroom)], dtype=float)


def _closest_fit(place: Callable[[float], Pose], k: CameraIntrinsics, points: np.ndarray) -> CameraSpec:
    """The camera at the smallest distance (``place(distance)`` gives its pose; 0.3-6 m, 1 cm steps) that fits
    ``points`` in the image with a :data:`FIT_MARGIN` border; ``ValueError`` when none does."""
    for distance in np.arange(0.3, 6.0, 0.01):
        camera = CameraSpec(intrinsics=k, extrinsics=place(float(distance)))
        if _fits(camera, points):
            return camera
    raise ValueError("no camera distance up to 6 m fits the table in the image; widen the field of view")


def _away_from(base_xy: Sequence[float], center: np.ndarray) -> np.ndarray:
    away = center[:2] - np.asarray(base_xy[:2], dtype=float)
    return away / np.linalg.norm(away) if np.linalg.norm(away) > 1e-6 else np.array([1.0, 0.0])


def oblique_camera(
    bounds: tuple[float, float, float, float],
    top_z: float = 0.0,
    base_xy: Sequence[float] = (0.0, 0.0),
    *,
    elevation_deg: float = 45.0,
    azimuth_deg: float = 0.0,
    intrinsics: CameraIntrinsics | None = None,
    headroom_m: float = 0.15,
) -> CameraSpec:
    """A camera looking at a table top from the side opposite the arm, ``elevation_deg`` above the horizontal.

    ``bounds`` is the table top (x_min, x_max, y_min, y_max) at height ``top_z``; the camera looks at it
    from the direction pointing away from the arm's base (turned by ``azimuth_deg`` about the vertical), as a
    person standing across the table would see it, world up at the top of the image. It stands as close as lets
    the whole table top and ``headroom_m`` above it fit in the image with a :data:`FIT_MARGIN` border, aimed so
    the table sits in the middle of the image's rows. The
    defaults give the benchmark tasks' view: heights, faces and tilts visible, the arm in the background.
    """
    k = intrinsics or intrinsics_for(640, 480)
    x0, x1, y0, y1 = bounds
    center = np.array([(x0 + x1) / 2, (y0 + y1) / 2, top_z])
    away = _away_from(base_xy, center)
    az = math.radians(azimuth_deg)
    away = rotate(quat_from_yaw(az), (away[0], away[1], 0.0))[:2]
    el = math.radians(elevation_deg)
    direction = np.array([away[0] * math.cos(el), away[1] * math.cos(el), math.sin(el)])
    points = _workspace_points(bounds, top_z, headroom_m)

    def fitted(aim: np.ndarray) -> CameraSpec:
        return _closest_fit(lambda d: look_at(center + d * direction, aim), k, points)

    # Aimed at the centre, a table seen at an angle sits low in the image (its near edge is wider): aim instead
    # at the table point seen at the middle of the table's rows, which centres it vertically, and fit again.
    first = fitted(center)
    v = project(points, first)[:, 1]
    eye = np.asarray(first.extrinsics.position)
    ray = deproject(k.cx, float(v.min() + v.max()) / 2, 1.0, first) - eye
    aim = eye + ray * (top_z - eye[2]) / ray[2] if ray[2] < -1e-9 else center
    return fitted(aim)


def top_down_camera(
    bounds: tuple[float, float, float, float],
    top_z: float = 0.0,
    base_xy: Sequence[float] = (0.0, 0.0),
    *,
    intrinsics: CameraIntrinsics | None = None,
    height_m: float | None = None,
) -> CameraSpec:
    """A camera straight down over the table top's centre, the arm's side at the top of the image.

    So turned, it shows the table the way :func:`oblique_camera` does (the arm at the top, the same side on the
    left), seen from above. At ``height_m`` above the top when given, else as low as fits the whole table top.
    """
    k = intrinsics or intrinsics_for(640, 480)
    x0, x1, y0, y1 = bounds
    center = np.array([(x0 + x1) / 2, (y0 + y1) / 2, top_z])
    away = _away_from(base_xy, center)
    up = (-float(away[0]), -float(away[1]), 0.0)

    def above(height: float) -> Pose:
        return look_at(center + np.array([0.0, 0.0, height]), center, up=up)

    if height_m is not None:
        return CameraSpec(intrinsics=k, extrinsics=above(height_m))
    return _closest_fit(above, k, _workspace_points(bounds, top_z, 0.0))


def extrinsic_matrix(extrinsics: Pose) -> np.ndarray:
    """4x4 camera-to-world transform (OpenCV frame)."""
    t = np.eye(4)
    t[:3, :3] = quat_to_matrix(extrinsics.orientation)
    t[:3, 3] = extrinsics.position
    return t


def view_matrix(extrinsics: Pose) -> list[float]:
    """OpenGL view matrix (world-to-camera, GL frame), column-major."""
    cam_to_world = extrinsic_matrix(extrinsics)
    cam_to_world[:3, :3] = cam_to_world[:3, :3] @ _CV_TO_GL
    view = np.linalg.inv(cam_to_world)
    return [float(v) for v in view.T.reshape(-1)]


def projection_matrix(k: CameraIntrinsics) -> list[float]:
    """OpenGL projection matrix matching the pinhole intrinsics (pixel centres at integers), column-major."""
    w, h, n, f = k.width, k.height, k.near, k.far
    cx, cy = k.cx + 0.5, k.cy + 0.5
    proj = np.array(
        [
            [2 * k.fx / w, 0.0, 1 - 2 * cx / w, 0.0],
            [0.0, 2 * k.fy / h, 2 * cy / h - 1, 0.0],
            [0.0, 0.0, -(f + n) / (f - n), -2 * f * n / (f - n)],
            [0.0, 0.0, -1.0, 0.0],
        ]
    )
    return [float(v) for v in proj.T.reshape(-1)]


def depth_from_buffer(zbuf: np.ndarray, k: CameraIntrinsics) -> np.ndarray:
    """Metric depth (camera z, metres) from an OpenGL depth buffer in [0, 1]."""
    n, f = k.near, k.far
    z = np.asarray(zbuf, dtype=np.float64)
    return (f * n / (f - (f - n) * z)).astype(np.float32)


def project(points_world: np.ndarray | Sequence[float], camera: CameraSpec) -> np.ndarray:
    """Pixel coordinates (u, v) and depth of world points: returns an (N, 3) array of u, v, depth."""
    pts = np.atleast_2d(np.asarray(points_world, dtype=float))
    world_to_cam = np.linalg.inv(extrinsic_matrix(camera.extrinsics))
    pc = pts @ world_to_cam[:3, :3].T + world_to_cam[:3, 3]
    k = camera.intrinsics
    z = pc[:, 2]
    u = k.fx * pc[:, 0] / z + k.cx
    v = k.fy * pc[:, 1] / z + k.cy
    return np.stack([u, v, z], axis=1)


def deproject(u: float, v: float, depth: float, camera: CameraSpec) -> np.ndarray:
    """World point of pixel (u, v) at the given depth (metres along the optical axis)."""
    k = camera.intrinsics
    pc = np.array([(u - k.cx) / k.fx * depth, (v - k.cy) / k.fy * depth, depth, 1.0])
    return (extrinsic_matrix(camera.extrinsics) @ pc)[:3]


def pixel_to_world(u: float, v: float, depth_image: np.ndarray, camera: CameraSpec) -> np.ndarray:
    """Back-project a pixel through a depth image; ``ValueError`` when it is outside the image or has no depth."""
    k = camera.intrinsics
    if not (0 <= u <= k.width - 1 and 0 <= v <= k.height - 1):
        raise ValueError(f"pixel ({u:.1f}, {v:.1f}) is outside the {k.width}x{k.height} image")
    d = float(depth_image[round(v), round(u)])
    if not np.isfinite(d) or d >= k.far * 0.999:
        raise ValueError(f"pixel ({u:.0f}, {v:.0f}) has no depth (background); pick a pixel on a surface")
    return deproject(u, v, d, camera)


def encode_png(rgb: np.ndarray) -> EncodedImage:
    """An HxWx3 uint8 array as a base64 PNG contract."""
    from PIL import Image

    arr = np.ascontiguousarray(np.asarray(rgb, dtype=np.uint8)[:, :, :3])
    buf = io.BytesIO()
    Image.fromarray(arr, mode="RGB").save(buf, format="PNG", compress_level=3)
    return EncodedImage(width=arr.shape[1], height=arr.shape[0], data=base64.b64encode(buf.getvalue()).decode())


def decode_png(image: EncodedImage) -> np.ndarray:
    """The HxWx3 uint8 array of an encoded PNG."""
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(base64.b64decode(image.data))).convert("RGB"))


def png_bytes(image: EncodedImage) -> bytes:
    """Raw PNG bytes of an encoded image (for writing artefact files)."""
    return base64.b64decode(image.data)


def encode_depth(depth: np.ndarray) -> DepthImage:
    """An HxW float array (metres) as a depth contract."""
    arr = np.ascontiguousarray(np.asarray(depth, dtype="<f4"))
    return DepthImage(width=arr.shape[1], height=arr.shape[0], data=base64.b64encode(arr.tobytes()).decode())


def decode_depth(depth: DepthImage) -> np.ndarray:
    """The HxW float32 array (metres) of a depth contract."""
    raw = base64.b64decode(depth.data)
    return np.frombuffer(raw, dtype="<f4").reshape(depth.height, depth.width)


#: Neighbouring depths further apart than this (metres) are a discontinuity: no interpolation across it.
DEPTH_EDGE_M = 0.01


def interpolated_depth(depth: np.ndarray, u: float, v: float, far: float) -> float | None:
    """Bilinear depth at a fractional pixel, or None where a neighbour is background or across a depth edge."""
    h, w = depth.shape
    u0, v0 = min(max(math.floor(u), 0), w - 1), min(max(math.floor(v), 0), h - 1)
    u1, v1 = min(u0 + 1, w - 1), min(v0 + 1, h - 1)
    quad = np.array([[depth[v0, u0], depth[v0, u1]], [depth[v1, u0], depth[v1, u1]]], dtype=float)
    if not np.all(np.isfinite(quad)) or quad.max() >= far * 0.999 or quad.max() - quad.min() > DEPTH_EDGE_M:
        return None
    fu, fv = min(max(u - u0, 0.0), 1.0), min(max(v - v0, 0.0), 1.0)
    top = quad[0, 0] * (1 - fu) + quad[0, 1] * fu
    bottom = quad[1, 0] * (1 - fu) + quad[1, 1] * fu
    return float(top * (1 - fv) + bottom * fv)


def back_project(observation: Observation, pixel: tuple[float, float], view: ViewName = "scene") -> np.ndarray:
    """World point (metres) of an image pixel (u, v) through the depth image and camera of one of its views.

    :func:`pixel_to_world` checks the pixel and reads the nearest pixel's depth; where the four neighbouring
    depths lie on one surface the depth is interpolated bilinearly instead (seen obliquely, a surface's depth
    changes by millimetres across half a pixel). ``ValueError`` when the observation has no depth image, the
    pixel is outside the image, or it has no depth (the background).
    """
    seen = view_of(observation, view)
    if seen.depth is None:
        raise ValueError(f"the {view!r} view has no depth image; fetch it with depth=true to back-project a pixel")
    k = seen.camera.intrinsics
    depth = decode_depth(seen.depth)
    if depth.shape != (k.height, k.width):
        raise ValueError(
            f"the depth image is {depth.shape[1]}x{depth.shape[0]} but the camera's is {k.width}x{k.height}"
        )
    camera = camera_spec(seen.camera)
    u, v = float(pixel[0]), float(pixel[1])
    point = pixel_to_world(u, v, depth, camera)
    d = interpolated_depth(depth, u, v, k.far)
    return point if d is None else deproject(u, v, d, camera)


def mark_pixel(image: EncodedImage, pixel: tuple[float, float], radius: int = 6) -> EncodedImage:
    """The image with a magenta crosshair at ``pixel`` (how a grounded pixel is shown)."""
    rgb = np.array(decode_png(image))
    h, w = rgb.shape[:2]
    u, v = round(pixel[0]), round(pixel[1])
    color = np.array([255, 0, 255], dtype=np.uint8)
    rgb[max(0, v - 1) : v + 2, max(0, u - radius) : u + radius + 1] = color
    rgb[max(0, v - radius) : v + radius + 1, max(0, u - 1) : u + 2] = color
    return encode_png(rgb[:h, :w])
