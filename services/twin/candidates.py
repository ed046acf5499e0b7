"""What every candidate generator shares: the body's heading convention, the seeded stream of each candidate,
the resting height of an orientation and the heading sampled around."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import ObjectSpec
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import box_corners, quat_from_yaw, quat_multiply, quat_to_matrix, wrap_angle


def heading_of(q: Sequence[float]) -> float:
    """Heading (radians) of a body: its x axis projected on the world xy plane.

    When the x axis stands (nearly) vertical, the y axis's heading minus 90 degrees, so a heading
    is defined on every resting face; it is the same convention as :func:`adaptpnp.geometry.yaw_of`
    whenever the x axis is horizontal enough to have one.
    """
    m = quat_to_matrix(q)
    if math.hypot(m[0, 0], m[1, 0]) > 0.2:
        return math.atan2(m[1, 0], m[0, 0])
    return wrap_angle(math.atan2(m[1, 1], m[0, 1]) - math.pi / 2)


def with_heading(q: Sequence[float], yaw: float) -> tuple[float, float, float, float]:
    """``q`` turned about world z so its heading is ``yaw``; roll and pitch (the resting face) are kept."""
    dq = quat_from_yaw(yaw - heading_of(q))
    out = quat_multiply(dq, q)
    return (float(out[0]), float(out[1]), float(out[2]), float(out[3]))


def resting_offset(obj: ObjectSpec, orientation: Sequence[float]) -> float:
    """Height of the object's centre above its lowest point at an orientation (the same for any heading)."""
    corners = box_corners((0.0, 0.0, 0.0), orientation, obj.size)
    return float(-corners[:, 2].min())


def anchor_heading(request: SampleRequest, current: Pose) -> float:
    """The heading sampled around: ``anchor_yaw``, else the object's current heading."""
    return float(request.anchor_yaw) if request.anchor_yaw is not None else heading_of(current.orientation)


def candidate_rng(seed: int, sample_id: int) -> np.random.Generator:
    """The generator of candidate ``sample_id``: seeded by ``(seed, sample_id)`` only."""
    return np.random.default_rng(np.random.SeedSequence([seed % 2**64, sample_id]))


def _up_in_body(q: Sequence[float]) -> np.ndarray:
    """World up expressed in the body frame (which face points down, in effect)."""
    return quat_to_matrix(q)[2, :]


def _angle_between(a: np.ndarray, b: np.ndarray) -> float:
    return math.acos(max(-1.0, min(1.0, float(np.dot(a, b)))))


def _quat_angle(a: Sequence[float], b: Sequence[float]) -> float:
    d = abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])
    return 2.0 * math.acos(min(1.0, d))
