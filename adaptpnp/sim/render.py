"""Rendering a world with pybullet's TinyRenderer (no GPU, no screen) and building observations."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from adaptpnp.camera import depth_from_buffer, encode_depth, encode_png, projection_matrix, view_matrix
from adaptpnp.contracts.observation import (
    CameraInfo,
    ObjectDescription,
    Observation,
    ObservationView,
    SceneDescription,
)
from adaptpnp.contracts.scene import CameraSpec, SceneSpec
from adaptpnp.geometry import quat_to_matrix, yaw_of
from adaptpnp.sim.world import TABLE_NAME, World

#: Widest opening of the Franka Panda gripper, metres.
PANDA_MAX_APERTURE_M = 0.08


def render(
    client: int, camera: CameraSpec, *, segmentation: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """RGB (HxWx3 uint8), metric depth (HxW float32) and optionally the segmentation mask of a client."""
    k = camera.intrinsics
    flags = 0 if segmentation else p.ER_NO_SEGMENTATION_MASK
    _, _, rgba, zbuf, seg = p.getCameraImage(
        k.width,
        k.height,
        viewMatrix=view_matrix(camera.extrinsics),
        projectionMatrix=projection_matrix(k),
        renderer=p.ER_TINY_RENDERER,
        flags=flags,
        lightDirection=(0.4, -0.3, 1.0),
        shadow=0,
        physicsClientId=client,
    )
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(k.height, k.width, 4)[:, :, :3]
    depth = depth_from_buffer(np.asarray(zbuf, dtype=np.float64).reshape(k.height, k.width), k)
    mask = np.asarray(seg, dtype=np.int32).reshape(k.height, k.width) if segmentation else None
    return rgb, depth, mask


def camera_info(camera: CameraSpec) -> CameraInfo:
    """The camera contract with both OpenCV and OpenGL matrices."""
    return CameraInfo(
        intrinsics=camera.intrinsics,
        extrinsics=camera.extrinsics,
        view_matrix=view_matrix(camera.extrinsics),
        projection_matrix=projection_matrix(camera.intrinsics),
    )


def describe(world: World, *, gripper_aperture_m: float = PANDA_MAX_APERTURE_M) -> SceneDescription:
    """A structured description of the world as a perception stack would give it, and the same in words.

    It reports what can be seen (names, shapes, sizes, poses), never what a task's solution is.
    """
    spec = world.spec
    t = spec.table
    bounds = (
        t.center[0] - t.size[0] / 2,
        t.center[0] + t.size[0] / 2,
        t.center[1] - t.size[1] / 2,
        t.center[1] + t.size[1] / 2,
    )
    bodies: list[ObjectDescription] = [
        ObjectDescription(
            name=TABLE_NAME,
            role="table",
            shape="box",
            size_m=(t.size[0], t.size[1], t.thickness),
            position=(t.center[0], t.center[1], t.height - t.thickness / 2),
            yaw_deg=0.0,
            upright=True,
        )
    ]
    lines = [
        f"A table top at z={t.height:.3f} m spans x {bounds[0]:.2f} to {bounds[1]:.2f} m"
        f" and y {bounds[2]:.2f} to {bounds[3]:.2f} m;"
        f" the robot base stands at ({spec.robot.base_pose.position[0]:.2f}, {spec.robot.base_pose.position[1]:.2f})."
    ]
    for role, items in (("fixture", spec.fixtures), ("object", spec.objects)):
        for body in items:
            pose = world.get_pose(body.name)
            up = float(quat_to_matrix(pose.orientation)[2, 2]) > math.cos(math.radians(10))
            yaw = math.degrees(yaw_of(pose.orientation))
            bodies.append(
                ObjectDescription(
                    name=body.name,
                    role=role,
                    shape=body.shape.value,
                    size_m=body.size,
                    position=pose.position,
                    yaw_deg=yaw,
                    upright=up,
                    orientation=pose.orientation,
                )
            )
            x, y, z = pose.position
            lines.append(
                f"{'Movable object' if role == 'object' else 'Static fixture'} '{body.name}': a {body.shape.value} of "
                f"{body.size[0]:.3f} x {body.size[1]:.3f} x {body.size[2]:.3f} m at ({x:.3f}, {y:.3f}, {z:.3f}), "
                f"heading {yaw:.0f} deg{'' if up else ', tilted'}."
            )
    target = spec.target
    if target.pose is not None:
        tp = target.pose
        lines.append(
            f"Target: '{target.object}' at ({tp.position[0]:.3f}, {tp.position[1]:.3f}, {tp.position[2]:.3f}), "
            f"heading {math.degrees(yaw_of(tp.orientation)):.0f} deg (shown translucent)."
        )
    else:
        assert target.region is not None
        c = target.region.center
        lines.append(f"Target: '{target.object}' inside the region centred at ({c[0]:.3f}, {c[1]:.3f}, {c[2]:.3f}).")
    lines.append(f"The gripper opens at most {gripper_aperture_m * 100:.0f} cm.")
    return SceneDescription(
        text=" ".join(lines),
        scene_name=spec.name,
        bodies=bodies,
        table_top_z=t.height,
        table_bounds=bounds,
        target_object=target.object,
        target_pose=target.pose,
        target_region_center=target.region.center if target.region is not None else None,
        gripper_max_aperture_m=gripper_aperture_m,
    )


def observe(
    world: World,
    *,
    with_depth: bool = True,
    show_target: bool = True,
    gripper_aperture_m: float = PANDA_MAX_APERTURE_M,
) -> Observation:
    """Render the world's camera and package image, depth, poses, camera matrices and description.

    With ``show_target`` the target is drawn into the colour image (a translucent ghost of the
    object for a pose target, a yellow box for a region), as in the paper's task figures; the
    depth image is never altered.
    """
    rgb, depth, _ = render(world.client, world.spec.camera)
    if show_target:
        rgb = draw_target(rgb, world.spec)
    top = None
    if world.spec.top_camera is not None:
        top_rgb, top_depth, _ = render(world.client, world.spec.top_camera)
        if show_target:
            top_rgb = draw_target(top_rgb, world.spec, world.spec.top_camera)
        top = ObservationView(
            rgb=encode_png(top_rgb),
            depth=encode_depth(top_depth) if with_depth else None,
            camera=camera_info(world.spec.top_camera),
        )
    return Observation(
        rgb=encode_png(rgb),
        depth=encode_depth(depth) if with_depth else None,
        camera=camera_info(world.spec.camera),
        top=top,
        object_poses=world.object_poses(),
        description=describe(world, gripper_aperture_m=gripper_aperture_m),
        sim_time_s=world.sim_time,
    )


def _convex_hull(points: np.ndarray) -> list[tuple[float, float]]:
    """2D convex hull (monotone chain) of an (N, 2) array, counter-clockwise."""
    pts = sorted({(float(x), float(y)) for x, y in points})
    if len(pts) <= 2:
        return pts

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for pt in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], pt) <= 0:
            lower.pop()
        lower.append(pt)
    upper: list[tuple[float, float]] = []
    for pt in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], pt) <= 0:
            upper.pop()
        upper.append(pt)
    return lower[:-1] + upper[:-1]


def overlay_ghost(
    rgb: np.ndarray,
    camera: CameraSpec,
    pose_position: tuple[float, float, float],
    pose_orientation: tuple[float, float, float, float],
    size: tuple[float, float, float],
    *,
    color: tuple[int, int, int] = (40, 200, 255),
    alpha: float = 0.45,
    label: str | None = None,
) -> np.ndarray:
    """Draw a box of ``size`` at a pose translucent over an image, outlined, optionally numbered.

    The silhouette is the convex hull of the projected corners (occlusion is not modelled), which is
    what a visual prompt needs: where the candidate would stand, at a glance.
    """
    from PIL import Image, ImageDraw

    from adaptpnp.camera import project
    from adaptpnp.geometry import box_corners

    corners = box_corners(pose_position, pose_orientation, size)
    uvz = project(corners, camera)
    if np.any(uvz[:, 2] <= 0):
        return rgb
    hull = _convex_hull(uvz[:, :2])
    base = Image.fromarray(np.ascontiguousarray(rgb[:, :, :3]), mode="RGB").convert("RGBA")
    layer = Image.new("RGBA", base.size, (0, 0, 0, 0))
    draw = ImageDraw.Draw(layer)
    draw.polygon(hull, fill=(*color, int(255 * alpha)), outline=(*color, 255))
    out = Image.alpha_composite(base, layer)
    if label is not None:
        cu, cv = float(np.mean(uvz[:, 0])), float(np.mean(uvz[:, 1]))
        d = ImageDraw.Draw(out)
        r = 8
        d.ellipse((cu - r, cv - r, cu + r, cv + r), fill=(255, 255, 255, 255), outline=(0, 0, 0, 255))
        d.text((cu - 3 * len(label), cv - 6), label, fill=(0, 0, 0, 255))
    return np.asarray(out.convert("RGB"))


def draw_target(rgb: np.ndarray, spec: SceneSpec, camera: CameraSpec | None = None) -> np.ndarray:
    """The colour image (of ``camera``, the scene's main one by default) with the scene's target drawn translucent."""
    camera = camera or spec.camera
    target = spec.target
    if target.pose is not None:
        size = spec.object(target.object).size
        return overlay_ghost(
            rgb, camera, target.pose.position, target.pose.orientation, size, color=(60, 220, 120), alpha=0.35
        )
    assert target.region is not None
    r = target.region
    return overlay_ghost(
        rgb,
        camera,
        r.center,
        (0.0, 0.0, 0.0, 1.0),
        tuple(2 * h for h in r.half_extents),
        color=(250, 220, 40),
        alpha=0.35,
    )
