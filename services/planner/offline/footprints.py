"""Fixture footprints: the rectangle a static fixture covers on the table, read off its description.

A fixture's footprint is its x and y extents about its heading (for a tilted fixture such as a ramp an
approximation: the description gives no pitch). The scene facts use it to find the fixtures near an object
and to group touching fixtures; grounding uses it to put an anchor at a fixture's foot.
"""

from __future__ import annotations

import math

from adaptpnp.contracts import ObjectDescription

#: Fixtures whose footprints are this close are one group (a wall and its chamfer), metres.
FIXTURE_JOIN_M = 0.01


def footprint_point(f: ObjectDescription, x: float, y: float) -> tuple[float, float, float, str]:
    """The point of a fixture's footprint boundary nearest (x, y), the outward normal there, and the face's name.

    The footprint is the rectangle of the fixture's x and y extents about its heading (for a tilted
    fixture, such as a ramp, that is an approximation: the description gives no pitch).
    """
    yaw = math.radians(f.yaw_deg)
    c, sn = math.cos(yaw), math.sin(yaw)
    dx, dy = x - f.position[0], y - f.position[1]
    lx, ly = c * dx + sn * dy, -sn * dx + c * dy  # the point in the fixture's frame
    hx, hy = f.size_m[0] / 2, f.size_m[1] / 2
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
    yaw = math.radians(f.yaw_deg)
    dx, dy = x - f.position[0], y - f.position[1]
    lx, ly = math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy
    return abs(lx) <= f.size_m[0] / 2 and abs(ly) <= f.size_m[1] / 2


def footprint_outline(f: ObjectDescription, per_side: int = 8) -> list[tuple[float, float]]:
    """Points along the boundary of the fixture's footprint rectangle, world (x, y)."""
    yaw = math.radians(f.yaw_deg)
    c, sn = math.cos(yaw), math.sin(yaw)
    hx, hy = f.size_m[0] / 2, f.size_m[1] / 2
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
