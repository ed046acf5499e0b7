"""Planar geometry of pushing (numpy; a mesh body's contact hull from adaptpnp.assets): an object's footprint,
ray exits, contact samples, clearances."""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import ObjectSpec, Shape
from adaptpnp.geometry import box_corners, quat_to_matrix


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise 2D convex hull (monotone chain) of an (N, 2) array, without repeated points."""
    pts = sorted({(round(float(x), 9), round(float(y), 9)) for x, y in np.asarray(points, dtype=float)})
    if len(pts) <= 2:
        return np.asarray(pts, dtype=float)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for pt in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], pt) <= 1e-12:
            lower.pop()
        lower.append(pt)
    upper: list[tuple[float, float]] = []
    for pt in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], pt) <= 1e-12:
            upper.pop()
        upper.append(pt)
    return np.asarray(lower[:-1] + upper[:-1], dtype=float)


def footprint(spec: ObjectSpec, pose: Pose) -> np.ndarray:
    """The object's outline seen from above: the CCW convex hull of its projected shape, (N, 2) metres.

    A mesh's outline is its contact shape's (the V-HACD hull's vertices) projected, not its bounding box: a duck
    lying on its side fills about half of its box's outline, and pushes planned on the box's faces ended short of
    the body or met it at a corner that was not there."""
    if spec.shape is Shape.mesh and spec.mesh is not None:
        from adaptpnp.assets import contact_vertices  # trimesh: only for mesh bodies

        pts = np.asarray(contact_vertices(spec.mesh), dtype=float) @ quat_to_matrix(pose.orientation).T
        return convex_hull(pts[:, :2] + np.asarray(pose.position[:2], dtype=float))
    if (
        spec.shape is Shape.cylinder
        and abs(float(np.asarray(pose.orientation)[:2] @ np.asarray(pose.orientation)[:2])) < 1e-3
    ):
        r = spec.size[0] / 2
        ang = np.linspace(0, 2 * math.pi, 24, endpoint=False)
        c = np.asarray(pose.position[:2], dtype=float)
        return c + r * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    corners = box_corners(pose.position, pose.orientation, spec.size)
    return convex_hull(corners[:, :2])


def edges(hull: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(start, end, outward unit normal) of every hull edge longer than a millimetre."""
    out = []
    n = len(hull)
    for i in range(n):
        a, b = hull[i], hull[(i + 1) % n]
        d = b - a
        length = float(np.linalg.norm(d))
        if length < 1e-3:
            continue
        out.append((a, b, np.array([d[1], -d[0]]) / length))
    return out


def ray_exit(hull: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where a ray from a point inside the hull leaves it, and the outward normal of the edge it crosses."""
    u = np.asarray(direction, dtype=float)
    u = u / np.linalg.norm(u)
    best_t, best_n = math.inf, np.zeros(2)
    for a, _, n in edges(hull):
        den = float(n @ u)
        if den <= 1e-9:
            continue
        t = float(n @ (a - origin)) / den
        if 0 <= t < best_t:
            best_t, best_n = t, n
    if not math.isfinite(best_t):
        raise ValueError("the ray does not leave the outline (is the origin inside it?)")
    return origin + best_t * u, best_n


def clip_band(poly: np.ndarray, origin: np.ndarray, across: np.ndarray, half_width: float) -> np.ndarray:
    """The part of a convex polygon within ``half_width`` of the line through ``origin`` normal to ``across``."""
    v = np.asarray(across, dtype=float) / np.linalg.norm(across)
    out = np.asarray(poly, dtype=float)
    for sign in (1.0, -1.0):  # keep sign * (p - origin) . v <= half_width (Sutherland-Hodgman, one half-plane)
        if len(out) == 0:
            break
        f = sign * ((out - origin) @ v) - half_width
        kept = []
        for i in range(len(out)):
            a, b, fa, fb = out[i], out[(i + 1) % len(out)], f[i], f[(i + 1) % len(out)]
            if fa <= 0:
                kept.append(a)
            if fa * fb < 0:
                kept.append(a + (b - a) * (fa / (fa - fb)))
        out = np.asarray(kept, dtype=float).reshape(-1, 2)
    return out


def first_contact(hull: np.ndarray, origin: np.ndarray, direction: np.ndarray, half_width: float) -> float:
    """Where, along the unit ``direction``, a flat pusher face ``2 * half_width`` wide, centred on the line through
    ``origin`` and moving along it, first meets the outline: the least ``p . direction`` of the outline's part
    within its width. A corner ahead of the centre line is met before the point where that line leaves the outline
    (a 5.2 cm face pushing a box near a corner met it up to 2 cm early, and every push went twice as far)."""
    u = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    band = clip_band(hull, np.asarray(origin, dtype=float), np.array([-u[1], u[0]]), half_width)
    if len(band) == 0:
        return float(np.asarray(origin, dtype=float) @ u)
    return float((band @ u).min())


def contact_samples(hull: np.ndarray, *, spacing: float, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Points along every edge (at least ``margin`` from its ends) and their inward normals (the push directions)."""
    pts, normals = [], []
    for a, b, n in edges(hull):
        length = float(np.linalg.norm(b - a))
        usable = length - 2 * margin
        if usable < 0:
            continue
        k = max(1, int(usable // spacing) + 1)
        for s in np.linspace(margin, length - margin, k):
            pts.append(a + (b - a) * (s / length))
            normals.append(-n)
    return np.asarray(pts, dtype=float).reshape(-1, 2), np.asarray(normals, dtype=float).reshape(-1, 2)


def rectangle(center: np.ndarray, direction: np.ndarray, half_along: float, half_across: float) -> np.ndarray:
    """CCW corners of a rectangle centred at ``center`` with one axis along ``direction``."""
    u = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    v = np.array([-u[1], u[0]])
    c = np.asarray(center, dtype=float)
    return np.array(
        [
            c - u * half_along - v * half_across,
            c + u * half_along - v * half_across,
            c + u * half_along + v * half_across,
            c - u * half_along + v * half_across,
        ]
    )


def _point_segment(pnt: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    d = b - a
    t = float(np.clip((pnt - a) @ d / max(float(d @ d), 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(pnt - (a + t * d)))


def _inside(pnt: np.ndarray, poly: np.ndarray) -> bool:
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        if (b[0] - a[0]) * (pnt[1] - a[1]) - (b[1] - a[1]) * (pnt[0] - a[0]) < 0:
            return False
    return True


def _segments_cross(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> bool:
    def orient(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> float:
        return float((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    return orient(a, b, c) * orient(a, b, d) < 0 and orient(c, d, a) * orient(c, d, b) < 0


def polygon_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Distance between two convex CCW polygons (0 when they overlap)."""
    if any(_inside(pt, b) for pt in a) or any(_inside(pt, a) for pt in b):
        return 0.0
    for i in range(len(a)):
        for j in range(len(b)):
            if _segments_cross(a[i], a[(i + 1) % len(a)], b[j], b[(j + 1) % len(b)]):
                return 0.0
    best = math.inf
    for poly, other in ((a, b), (b, a)):
        for pt in poly:
            for i in range(len(other)):
                best = min(best, _point_segment(pt, other[i], other[(i + 1) % len(other)]))
    return best


def friction_radius(hull: np.ndarray, center: np.ndarray, n: int = 40) -> float:
    """The mean distance (metres) from ``center`` of the area inside the convex outline ``hull`` ((N, 2), CCW):
    the friction moment of a body on a uniformly pressed footprint is this times its sliding friction force (the
    c of Lynch's limit surface). Sampled at the centres of an ``n`` x ``n`` grid over the outline's bounding box
    (a square's 0.3826 x its side within 0.1%); 0 for an outline with no area."""
    hull = np.asarray(hull, dtype=float)
    lo, hi = hull.min(axis=0), hull.max(axis=0)
    cells = (np.arange(n) + 0.5) / n  # cell centres: an unbiased sample of the area
    xs, ys = np.meshgrid(lo[0] + cells * (hi[0] - lo[0]), lo[1] + cells * (hi[1] - lo[1]))
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1)
    inside = np.ones(len(pts), dtype=bool)
    for i in range(len(hull)):
        a, b = hull[i], hull[(i + 1) % len(hull)]
        inside &= (b[0] - a[0]) * (pts[:, 1] - a[1]) - (b[1] - a[1]) * (pts[:, 0] - a[0]) >= -1e-12
    if not inside.any():
        return 0.0
    return float(np.linalg.norm(pts[inside] - np.asarray(center, dtype=float), axis=1).mean())
