"""Pieces every benchmark scene shares: the default table, arm and camera."""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.camera import look_at
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import CameraIntrinsics, CameraSpec, FixtureSpec, RobotSpec, Shape, TableSpec

#: Position (metres) and yaw (radians) noise of the paper's randomisation: +-5 cm, +-30 degrees.
POSITION_NOISE_M = 0.05
YAW_NOISE_RAD = math.radians(30.0)


def default_table() -> TableSpec:
    """A 1.0 x 1.2 m table top at z = 0 in front of the arm."""
    return TableSpec(center=(0.5, 0.0), size=(1.0, 1.2), height=0.0, thickness=0.05, friction=0.5)


def default_robot() -> RobotSpec:
    """A Franka Panda at the world origin."""
    return RobotSpec()


def default_camera(width: int = 320, height: int = 240) -> CameraSpec:
    """Top-down third-person camera 1.25 m above the table; the far side of the table is the top of the image."""
    fx = 277.0 * width / 320.0
    intr = CameraIntrinsics(
        width=width, height=height, fx=fx, fy=fx, cx=(width - 1) / 2, cy=(height - 1) / 2, near=0.05, far=5.0
    )
    return CameraSpec(intrinsics=intr, extrinsics=look_at((0.5, 0.0, 1.25), (0.5, 0.0, 0.0), up=(1.0, 0.0, 0.0)))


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
