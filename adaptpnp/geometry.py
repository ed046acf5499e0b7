"""Pose and rotation math shared by every service (numpy only, no simulator).

Conventions: positions in metres in the world frame, quaternions as (x, y, z, w),
angles in radians. A pose is a (position, quaternion) pair, composed like
pybullet-planning's ``multiply``/``invert``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence

import numpy as np

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

IDENTITY_QUAT: Quat = (0.0, 0.0, 0.0, 1.0)


#: How far from 1 a squared norm may be for a quaternion to count as unit already (a few ulps).
UNIT_NORM_TOLERANCE = 8 * 2.220446049250313e-16


def quat_normalize(q: Sequence[float]) -> Quat:
    """Return ``q`` scaled to unit norm; raise ``ValueError`` for a (near) zero quaternion.

    Plain floats, no numpy: every :class:`~adaptpnp.contracts.common.Pose` is validated through it, and
    the twin builds and parses one per candidate, so numpy's per-call overhead would show.
    """
    x, y, z, w = (float(c) for c in q)
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z) and math.isfinite(w)):
        raise ValueError("quaternion components must be finite numbers")
    if abs(x * x + y * y + z * z + w * w - 1.0) <= UNIT_NORM_TOLERANCE:
        # Already unit to rounding: returned as given, so normalising is idempotent. Rescaling again would
        # change the last bits, and a scene spec sent through JSON would then simulate differently from the
        # same spec built in memory (contact-rich episodes amplify a 1e-16 difference to centimetres).
        return (x, y, z, w)
    scale = max(abs(x), abs(y), abs(z), abs(w))
    if scale > 0:  # avoids overflow in the norm of huge (finite) components
        x, y, z, w = x / scale, y / scale, z / scale, w / scale
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if scale == 0 or n * scale < 1e-9:
        raise ValueError("quaternion has zero norm; give a unit quaternion (x, y, z, w)")
    return (x / n, y / n, z / n, w / n)


def quat_multiply(a: Sequence[float], b: Sequence[float]) -> Quat:
    """Hamilton product ``a * b`` (apply ``b`` first, then ``a``)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def quat_conjugate(q: Sequence[float]) -> Quat:
    """Inverse of a unit quaternion."""
    x, y, z, w = q
    return (-x, -y, -z, w)


def quat_from_axis_angle(axis: Sequence[float], angle: float) -> Quat:
    """Quaternion for a rotation of ``angle`` radians about ``axis``."""
    ax = np.asarray(axis, dtype=float)
    ax = ax / np.linalg.norm(ax)
    s = math.sin(angle / 2.0)
    return (float(ax[0] * s), float(ax[1] * s), float(ax[2] * s), math.cos(angle / 2.0))


def quat_from_yaw(yaw: float) -> Quat:
    """Rotation of ``yaw`` radians about world z."""
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def quat_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    """Quaternion from extrinsic x-y-z (roll, pitch, yaw) angles, as pybullet's ``getQuaternionFromEuler``."""
    q = quat_from_axis_angle((1, 0, 0), roll)
    q = quat_multiply(quat_from_axis_angle((0, 1, 0), pitch), q)
    return quat_multiply(quat_from_axis_angle((0, 0, 1), yaw), q)


def quat_to_matrix(q: Sequence[float]) -> np.ndarray:
    """3x3 rotation matrix of a unit quaternion."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(m: np.ndarray) -> Quat:
    """Unit quaternion (x, y, z, w) of a 3x3 rotation matrix (Shepperd's method)."""
    m = np.asarray(m, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x = 0.25 * s, (m[2, 1] - m[1, 2]) / s
        y, z = (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x = (m[2, 1] - m[1, 2]) / s, 0.25 * s
        y, z = (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s
        y, z = 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s
        y, z = (m[1, 2] + m[2, 1]) / s, 0.25 * s
    return quat_normalize((x, y, z, w))


def rotate(q: Sequence[float], v: Sequence[float]) -> np.ndarray:
    """Rotate vector ``v`` by quaternion ``q``."""
    return quat_to_matrix(q) @ np.asarray(v, dtype=float)


def pose_multiply(
    a: tuple[Sequence[float], Sequence[float]], b: tuple[Sequence[float], Sequence[float]]
) -> tuple[Vec3, Quat]:
    """Compose poses: ``a * b`` maps frame b's coordinates through a."""
    pa, qa = a
    pb, qb = b
    p = np.asarray(pa, dtype=float) + rotate(qa, pb)
    return (float(p[0]), float(p[1]), float(p[2])), quat_multiply(qa, qb)


def pose_invert(a: tuple[Sequence[float], Sequence[float]]) -> tuple[Vec3, Quat]:
    """Inverse of a rigid transform."""
    p, q = a
    qi = quat_conjugate(q)
    pi = -rotate(qi, p)
    return (float(pi[0]), float(pi[1]), float(pi[2])), qi


def yaw_of(q: Sequence[float]) -> float:
    """Heading (radians) of the body x axis projected on the world xy plane."""
    x_axis = quat_to_matrix(q)[:, 0]
    return math.atan2(x_axis[1], x_axis[0])


def wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def quat_angle(a: Sequence[float], b: Sequence[float]) -> float:
    """Geodesic distance (radians, in [0, pi]) between two unit quaternions.

    Computed as ``2 atan2(|v|, |w|)`` of the relative rotation, accurate near zero where ``acos`` is not.
    """
    rx, ry, rz, rw = quat_multiply(quat_conjugate(a), b)
    return 2.0 * math.atan2(math.sqrt(rx * rx + ry * ry + rz * rz), abs(rw))


def quat_angle_acos(a: Sequence[float], b: Sequence[float]) -> float:
    """Rotation angle (radians, in [0, pi]) between two unit quaternions as ``2 acos(|a . b|)``.

    Equal to :func:`quat_angle` up to rounding (less accurate near zero). A function of its own because the twin's
    disturbance check is defined with this formula, and swapping the other in could flip a verdict at its threshold.
    """
    d = abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])
    return 2.0 * math.acos(min(1.0, d))


def heading_of(q: Sequence[float]) -> float:
    """Heading (radians) of a body: its x axis projected on the world xy plane.

    When the x axis stands (nearly) vertical, the y axis's heading minus 90 degrees, so a heading
    is defined on every resting face; it is the same convention as :func:`yaw_of` whenever the x
    axis is horizontal enough to have one.
    """
    m = quat_to_matrix(q)
    if math.hypot(m[0, 0], m[1, 0]) > 0.2:
        return math.atan2(m[1, 0], m[0, 0])
    return wrap_angle(math.atan2(m[1, 1], m[0, 1]) - math.pi / 2)


def with_heading(q: Sequence[float], yaw: float) -> Quat:
    """``q`` turned about world z so its heading (:func:`heading_of`) is ``yaw``; roll and pitch (the resting
    face) are kept."""
    dq = quat_from_yaw(yaw - heading_of(q))
    out = quat_multiply(dq, q)
    return (float(out[0]), float(out[1]), float(out[2]), float(out[3]))


def up_in_body(q: Sequence[float]) -> np.ndarray:
    """World up expressed in the body frame (which face points down, in effect)."""
    return quat_to_matrix(q)[2, :]


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """Angle (radians) between two unit vectors, their dot product clamped to [-1, 1]."""
    return math.acos(max(-1.0, min(1.0, float(np.dot(a, b)))))


def box_symmetries(size: Sequence[float], tol: float = 1e-4) -> list[Quat]:
    """Proper rotations mapping a cuboid of extents ``size`` (x, y, z) onto itself.

    A box with three distinct extents has the four-element group {identity, 180 degrees
    about x, y, z}; equal extents add the 90-degree (and diagonal) rotations.
    """
    sx, sy, sz = (float(s) for s in size)
    candidates: list[Quat] = []
    # the 24 rotations of the cube: permutation matrices with sign, det +1
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            m = np.zeros((3, 3))
            for row, col in enumerate(perm):
                m[row, col] = signs[row]
            if np.linalg.det(m) < 0.5:
                continue
            ext = np.abs(m) @ np.array([sx, sy, sz])
            if np.allclose(ext, [sx, sy, sz], atol=tol):
                candidates.append(matrix_to_quat(m))
    return candidates


def cylinder_symmetries(steps: int = 72) -> list[Quat]:
    """Discretised symmetry group of a cylinder about its z axis, plus the flip about x."""
    out: list[Quat] = []
    for k in range(steps):
        qz = quat_from_axis_angle((0, 0, 1), 2 * math.pi * k / steps)
        out.append(qz)
        out.append(quat_multiply(qz, quat_from_axis_angle((1, 0, 0), math.pi)))
    return out


def symmetric_orientation_error(
    q: Sequence[float], q_target: Sequence[float], symmetries: Iterable[Sequence[float]]
) -> float:
    """Geodesic orientation error (radians) to the target, minimised over the object's symmetries.

    ``symmetries`` are body-frame rotations ``g`` with ``q * g`` indistinguishable from ``q``.
    """
    best = math.pi
    for g in symmetries:
        best = min(best, quat_angle(quat_multiply(q, g), q_target))
    return best


def box_corners(position: Sequence[float], q: Sequence[float], size: Sequence[float]) -> np.ndarray:
    """The eight world-frame corners of a box of full extents ``size`` at a pose."""
    half = np.asarray(size, dtype=float) / 2.0
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    local = signs * half
    return local @ quat_to_matrix(q).T + np.asarray(position, dtype=float)


def segment_box_entry(
    start: Sequence[float], end: Sequence[float], position: Sequence[float], q: Sequence[float], size: Sequence[float]
) -> float | None:
    """Fraction along the segment ``start`` -> ``end`` where it first enters a box (full ``size`` at a pose), or None.

    The slab test in the box's frame; 0 when ``start`` is inside. What a line-of-sight check needs: a camera sees
    a point when no box is entered before it.
    """
    r = quat_to_matrix(q)
    p0 = r.T @ (np.asarray(start, dtype=float) - np.asarray(position, dtype=float))
    d = r.T @ (np.asarray(end, dtype=float) - np.asarray(start, dtype=float))
    half = np.asarray(size, dtype=float) / 2
    lo, hi = 0.0, 1.0
    for axis in range(3):
        if abs(d[axis]) < 1e-12:
            if abs(p0[axis]) > half[axis]:
                return None
            continue
        t0, t1 = sorted(((-half[axis] - p0[axis]) / d[axis], (half[axis] - p0[axis]) / d[axis]))
        lo, hi = max(lo, t0), min(hi, t1)
        if lo > hi:
            return None
    return float(lo)


def farthest_point_sampling(points: np.ndarray, k: int, seed: int = 0) -> np.ndarray:
    """Indices of ``k`` points chosen by farthest point sampling, starting from a seeded random point."""
    pts = np.asarray(points, dtype=float)
    n = len(pts)
    if n == 0 or k <= 0:
        return np.zeros(0, dtype=int)
    rng = np.random.default_rng(seed)
    chosen = [int(rng.integers(n))]
    d = np.linalg.norm(pts - pts[chosen[0]], axis=1)
    while len(chosen) < min(k, n):
        i = int(np.argmax(d))
        chosen.append(i)
        d = np.minimum(d, np.linalg.norm(pts - pts[i], axis=1))
    return np.asarray(chosen, dtype=int)
