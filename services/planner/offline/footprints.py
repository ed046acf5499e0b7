"""Footprints: the rectangle a body covers on the table, read off its description, whatever its axis labels.

A body rests with one of its axes (nearly) up (:func:`up_axis`, from its orientation); its footprint is the
rectangle of its other two extents about the heading of the first of them (:func:`planar_box`: for a body with
its z axis up, its x and y extents about its heading; for a tilted fixture such as a ramp, the same, an
approximation).
The scene facts use it to find the fixtures near an object and to group touching fixtures; grounding uses it to
put an anchor at a fixture's foot; :func:`resting_height` and :func:`resting_extents` give a body's height and
horizontal sides as it rests, so no rule assumes that body z is up.
"""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.contracts import ObjectDescription
from adaptpnp.geometry import quat_to_matrix


def up_axis(b: ObjectDescription, support_z: float | None = None) -> int:
    """The body axis (0, 1, 2) nearest world up as the body rests, from its orientation. A description without
    one says only ``upright`` (z up); when not upright, x or y: the one whose half extent is nearest the centre's
    height above ``support_z`` (the table top), else the shorter."""
    if b.orientation is not None:
        return int(np.argmax(np.abs(quat_to_matrix(b.orientation)[2, :])))
    if b.upright:
        return 2
    if support_z is None:
        return 0 if b.size_m[0] <= b.size_m[1] else 1
    rise = b.position[2] - support_z
    return min((0, 1), key=lambda i: abs(b.size_m[i] / 2 - rise))


def resting_height(b: ObjectDescription, support_z: float | None = None) -> float:
    """The body's extent along its up axis (:func:`up_axis`), metres."""
    return float(b.size_m[up_axis(b, support_z)])


def resting_extents(b: ObjectDescription, support_z: float | None = None) -> tuple[float, float]:
    """The body's two horizontal extents as it rests, (smaller, larger), metres."""
    up = up_axis(b, support_z)
    lo, hi = sorted(float(v) for i, v in enumerate(b.size_m) if i != up)
    return lo, hi


def planar_box(b: ObjectDescription) -> tuple[float, float, float]:
    """The footprint rectangle's half extents and heading (radians): the body's two horizontal axes, the first's
    heading. For a body with z up, its x and y half extents and its heading (``yaw_deg``)."""
    if b.orientation is None:
        return b.size_m[0] / 2, b.size_m[1] / 2, math.radians(b.yaw_deg)
    m = quat_to_matrix(b.orientation)
    up = up_axis(b)
    if up == 2 or abs(float(m[2, up])) < math.cos(RESTING_TILT_RAD):  # z up, or tilted (a ramp): x and y extents
        return b.size_m[0] / 2, b.size_m[1] / 2, math.radians(b.yaw_deg)
    i, j = (k for k in range(3) if k != up)
    return b.size_m[i] / 2, b.size_m[j] / 2, math.atan2(float(m[1, i]), float(m[0, i]))


#: A body whose up axis (:func:`up_axis`) is tilted more than this rests on no face (a ramp, a chamfer plate): its
#: footprint stays its x and y extents about its heading, as the description gives no better.
RESTING_TILT_RAD = math.radians(20.0)
#: Fixtures whose footprints are this close are one group (a wall and its chamfer), metres.
FIXTURE_JOIN_M = 0.01


def footprint_point(f: ObjectDescription, x: float, y: float) -> tuple[float, float, float, str]:
    """The point of a fixture's footprint boundary nearest (x, y), the outward normal there, and the face's name.

    The footprint is the rectangle of :func:`planar_box` (for a tilted fixture, such as a ramp, an
    approximation: the description gives no pitch).
    """
    hx, hy, yaw = planar_box(f)
    c, sn = math.cos(yaw), math.sin(yaw)
    dx, dy = x - f.position[0], y - f.position[1]
    lx, ly = c * dx + sn * dy, -sn * dx + c * dy  # the point in the fixture's frame
    qx, qy = min(max(lx, -hx), hx), min(max(ly, -hy), hy)
    if (qx, qy) == (lx, ly):  # inside the footprint: the nearest side
        margins = {"+x": hx - lx, "-x": lx + hx, "+y": hy - ly, "-y": ly + hy}
        face = min(margins, key=lambda k: (margins[k], k))
        qx, qy = {"+x": (hx, ly), "-x": (-hx, ly), "+y": (lx, hy), "-y": (lx, -hy)}[face]
        nx, ny = {"+x": (1.0, 0.0), "-x": (-1.0, 0.0), "+y": (0.0, 1.0), "-y": (0.0, -1.0)}[face]
    else:
        nx, ny = lx - qx, ly - qy
        norm = math.hypot(nx, ny)
        nx, ny = nx / norm, ny / norm
        face = ("+x" if nx > 0 else "-x") if abs(nx) >= abs(ny) else ("+y" if ny > 0 else "-y")
    wx, wy = f.position[0] + c * qx - sn * qy, f.position[1] + sn * qx + c * qy
    wnx, wny = c * nx - sn * ny, sn * nx + c * ny
    return wx, wy, math.atan2(wny, wnx), face


def footprint_distance(f: ObjectDescription, x: float, y: float) -> float:
    """Distance from (x, y) to the nearest point of the footprint's boundary (from inside too: to its nearest side)."""
    wx, wy, _, _ = footprint_point(f, x, y)
    return math.hypot(wx - x, wy - y)


def in_footprint(f: ObjectDescription, x: float, y: float) -> bool:
    """Whether (x, y) lies inside the fixture's footprint rectangle (its x and y extents about its heading)."""
    hx, hy, yaw = planar_box(f)
    dx, dy = x - f.position[0], y - f.position[1]
    lx, ly = math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy
    return abs(lx) <= hx and abs(ly) <= hy


def footprint_outline(f: ObjectDescription, per_side: int = 8) -> list[tuple[float, float]]:
    """Points along the boundary of the fixture's footprint rectangle, world (x, y)."""
    hx, hy, yaw = planar_box(f)
    c, sn = math.cos(yaw), math.sin(yaw)
    corners = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
    pts = []
    for (ax, ay), (bx, by) in zip(corners, corners[1:] + corners[:1], strict=True):
        for i in range(per_side):
            t = i / per_side
            lx, ly = ax + t * (bx - ax), ay + t * (by - ay)
            pts.append((f.position[0] + c * lx - sn * ly, f.position[1] + sn * lx + c * ly))
    return pts


def footprints_touch(a: ObjectDescription, b: ObjectDescription) -> bool:
    """Whether two fixtures' footprints overlap or come within :data:`FIXTURE_JOIN_M` (sampled outlines)."""
    for p, q in ((a, b), (b, a)):
        for x, y in footprint_outline(p):
            if in_footprint(q, x, y) or footprint_distance(q, x, y) <= FIXTURE_JOIN_M:
                return True
    return False


def footprint_gap(a: ObjectDescription, b: ObjectDescription) -> float:
    """Least distance between two footprints' outlines (sampled), 0 when they overlap."""
    gap = math.inf
    for p, q in ((a, b), (b, a)):
        for x, y in footprint_outline(p):
            if in_footprint(q, x, y):
                return 0.0
            gap = min(gap, footprint_distance(q, x, y))
    return gap
