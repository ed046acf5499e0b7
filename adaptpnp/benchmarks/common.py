"""Pieces every benchmark scene shares: the default table, arm and camera."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from adaptpnp.camera import intrinsics_for, oblique_camera, top_down_camera
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import CameraSpec, FixtureSpec, ObjectSpec, RobotSpec, Shape, TableSpec
from adaptpnp.geometry import box_corners, quat_conjugate, quat_multiply, quat_to_matrix

#: Position (metres) and yaw (radians) noise of the paper's randomisation: +-5 cm, +-30 degrees.
POSITION_NOISE_M = 0.05
YAW_NOISE_RAD = math.radians(30.0)


def default_table() -> TableSpec:
    """A 1.0 x 1.2 m table top at z = 0 in front of the arm."""
    return TableSpec(center=(0.5, 0.0), size=(1.0, 1.2), height=0.0, thickness=0.05, friction=0.5)


def default_robot() -> RobotSpec:
    """A Franka Panda at the world origin."""
    return RobotSpec()


def table_bounds(table: TableSpec) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) of a table top, metres."""
    (cx, cy), (sx, sy) = table.center, table.size
    return cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2


def default_camera(table: TableSpec | None = None, width: int = 640, height: int = 480) -> CameraSpec:
    """The benchmark's observation camera: across the table from the arm, 45 degrees up, fitted to the table top.

    60-degree horizontal field of view; the whole table top and 15 cm above it are in the image. Heights, faces
    and tilts a top-down image hides (a book standing in its row, a card leaning on a wall) are visible.
    """
    t = table or default_table()
    return oblique_camera(table_bounds(t), t.height, intrinsics=intrinsics_for(width, height))


def default_top_camera(table: TableSpec | None = None, width: int = 640, height: int = 480) -> CameraSpec:
    """The benchmark's second camera: straight down over the table top, turned like the first (the arm at the top)."""
    t = table or default_table()
    return top_down_camera(table_bounds(t), t.height, intrinsics=intrinsics_for(width, height))


def default_cameras(table: TableSpec) -> dict[str, CameraSpec]:
    """``camera`` and ``top_camera`` of a benchmark scene on ``table`` (keyword arguments of SceneSpec)."""
    return {"camera": default_camera(table), "top_camera": default_top_camera(table)}


def jitter(rng: np.random.Generator, center: tuple[float, float], yaw: float = 0.0) -> tuple[float, float, float]:
    """(x, y, yaw) perturbed uniformly by the paper's +-5 cm and +-30 degrees."""
    x = center[0] + rng.uniform(-POSITION_NOISE_M, POSITION_NOISE_M)
    y = center[1] + rng.uniform(-POSITION_NOISE_M, POSITION_NOISE_M)
    return float(x), float(y), float(yaw + rng.uniform(-YAW_NOISE_RAD, YAW_NOISE_RAD))


#: The raised pad the card tasks' targets lie on: side and height, metres. A card (1.3-1.5 cm thick) pushed
#: against its 2 cm step is blocked, so the card reaches its target only by being picked up and placed.
PAD_SIDE_M = 0.20
PAD_HEIGHT_M = 0.02


def target_pad(center: tuple[float, float], name: str = "pad", side: float = PAD_SIDE_M) -> FixtureSpec:
    """A static square pad ``side`` wide and ``PAD_HEIGHT_M`` tall, centred at ``center`` on the table (z = 0)."""
    return FixtureSpec(
        name=name,
        shape=Shape.box,
        size=(side, side, PAD_HEIGHT_M),
        friction=0.5,
        color=(0.75, 0.72, 0.6, 1.0),
        pose=Pose(position=(center[0], center[1], PAD_HEIGHT_M / 2)),
    )


def relabel_axes(obj: ObjectSpec, rotation: Sequence[float]) -> ObjectSpec:
    """The same physical object described in a body frame turned by ``rotation`` (a quaternion that maps the new
    body axes onto the old: a quarter turn about x, say, puts the old body z along the new body y).

    Its world geometry is unchanged: the world orientation becomes ``q * rotation``, a compound's parts are posed
    in the new frame and ``size`` is their bounding box, a plain box's size is permuted. ``rotation`` must turn
    axes onto axes (multiples of 90 degrees) so that the box stays a box; meshes are not relabelled (their frame
    is the mesh file's).
    """
    r = quat_to_matrix(rotation)
    if not np.allclose(np.abs(r), np.round(np.abs(r)), atol=1e-9):
        raise ValueError("relabel_axes takes a rotation that turns axes onto axes (multiples of 90 degrees)")
    r = np.round(r)  # exactly a signed permutation: sizes and positions are permuted, not rounded off
    if obj.mesh is not None:
        raise ValueError(f"{obj.name!r} is a mesh: its body frame is the mesh's own")
    inverse = quat_conjugate(rotation)
    orientation = quat_multiply(obj.pose.orientation, rotation)
    pose = obj.pose.model_copy(update={"orientation": orientation})
    if obj.parts is None:
        size = tuple(float(v) for v in np.abs(r.T) @ np.asarray(obj.size))
        return obj.model_copy(update={"size": size, "pose": pose})
    parts = []
    for pt in obj.parts:
        position = tuple(float(v) for v in r.T @ np.asarray(pt.pose.position))
        parts.append(
            pt.model_copy(
                update={"pose": Pose(position=position, orientation=quat_multiply(inverse, pt.pose.orientation))}
            )
        )
    corners = np.concatenate([box_corners(pt.pose.position, pt.pose.orientation, pt.size) for pt in parts])
    size = tuple(float(v) for v in corners.max(axis=0) - corners.min(axis=0))
    return ObjectSpec.model_validate({**obj.model_dump(), "size": size, "pose": pose, "parts": parts})
