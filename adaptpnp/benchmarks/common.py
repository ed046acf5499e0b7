"""Pieces every benchmark scene shares: the default table, arm and camera."""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.camera import intrinsics_for, oblique_camera, top_down_camera
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import CameraSpec, FixtureSpec, RobotSpec, Shape, TableSpec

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
