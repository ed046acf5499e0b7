"""Push paths around obstacles: when the straight push of the object to its target is blocked, a path of waypoints.

A push slides the object over the table; what it must not meet is a fixture, or another object the plan does not
mean to move. This module finds, from the scene description alone, whether the object's swept footprint on the
straight way to its target comes within :data:`CLEARANCE_M` of such a body, and if so the shortest path of at most
:data:`MAX_WAYPOINTS` waypoints that keeps it clear, on the table and within the arm's reach.

The geometry is exact for convex outlines (every body's outline is the convex hull of its oriented bounding box's
corners, seen from above):

- the object translates while a push moves it and keeps its heading within :data:`HEADING_SLACK_RAD` (the twin samples
  a grounded push's sub-goal within that of the current heading; the last push turns it to the target heading), so its
  footprint is the hull of its outline at those headings;
- in the object's configuration space (its centre), an obstacle is the Minkowski difference of the obstacle's outline
  and that footprint, grown by :data:`CLEARANCE_M` (a circumscribed 16-gon, so never less): a convex polygon;
- the object's swept footprint along a segment clears an obstacle exactly when the centre's segment misses that
  polygon; the path is the shortest one over the visibility graph of the corners of each polygon's bounding
  rectangle along the obstacle's heading (:data:`CORNER_OFFSET_M` beyond it), each vertex on the table and within
  reach, and each leg's pusher (behind the object, :data:`PUSHER_BACK_M` beyond its outline) clear of every body
  where it starts and within reach where it starts and ends.

A start or target inside an obstacle's grown polygon (a target set against a fixture's face, an object lying close to
a block) is checked against that obstacle's polygon for the object's footprint at its current heading only, without
the clearance.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from adaptpnp.contracts import ObjectDescription, SceneDescription
from adaptpnp.geometry import box_corners, quat_from_yaw
from services.planner.offline.reach import MIN_REACH_M, base_distance, max_planar_reach

Point = tuple[float, float]

#: The swept footprint keeps this far from every obstacle's outline, metres (the corridor clearance of the scene
#: facts: a push drifts sideways by about this much).
CLEARANCE_M = 0.02
#: The pushed object's heading may change this much during a push, radians (the twin's default ``yaw_range_rad``:
#: a grounded push sub-goal is sampled within it of the current heading).
HEADING_SLACK_RAD = 0.35
#: Waypoints lie this far beyond each grown obstacle's bounding rectangle (a centre near one stays outside), m.
CORNER_OFFSET_M = 0.01
#: The pusher starts this far behind the object's outline on each leg; that point keeps CLEARANCE_M from bodies, m.
PUSHER_BACK_M = 0.06
#: Each waypoint costs as much as this much more path (a push step of its own, with its own drift), metres.
WAYPOINT_COST_M = 0.05
#: A plan's path keeps its waypoints and pusher this far inside the reach model (grounding then finds the rest of the
#: path from where a push left the object, a few centimetres off, without the margin), metres.
PLAN_REACH_MARGIN_M = 0.03
#: Paths with more waypoints than this are not proposed (each is a push step).
MAX_WAYPOINTS = 3
#: Directions of the polygon that stands for the clearance disc.
_DISC_SIDES = 16


@dataclass(frozen=True)
class Detour:
    """A push path around what blocks the straight way: ``waypoints`` (x, y) between the object and its target,
    ``blockers`` the bodies the straight way would meet, ``length_m`` the path's length."""

    waypoints: tuple[Point, ...]
    blockers: tuple[str, ...]
    length_m: float


def _hull(points: Sequence[Point] | np.ndarray) -> list[Point]:
    """The convex hull of 2D points, counter-clockwise (Andrew's monotone chain)."""
    pts = sorted({(round(float(x), 9), round(float(y), 9)) for x, y in points})
    if len(pts) <= 2:
        return pts

    def cross(o: Point, a: Point, b: Point) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[Point] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[Point] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def outline(b: ObjectDescription) -> list[Point]:
    """A body's outline seen from above: the hull of its oriented bounding box's corners (x, y), world frame."""
    q = b.orientation if b.orientation is not None else quat_from_yaw(math.radians(b.yaw_deg))
    return _hull(box_corners(b.position, q, b.size_m)[:, :2])


def _footprint(obj: ObjectDescription, headings: Sequence[float]) -> list[Point]:
    """The object's outline about its centre, turned to each of ``headings`` (radians, absolute) and merged."""
    cx, cy = obj.position[0], obj.position[1]
    rel = [(x - cx, y - cy) for x, y in outline(obj)]
    yaw0 = math.radians(obj.yaw_deg)
    pts: list[Point] = []
    for h in headings:
        c, s = math.cos(h - yaw0), math.sin(h - yaw0)
        pts.extend((c * x - s * y, s * x + c * y) for x, y in rel)
    return _hull(pts)


def _grow(poly: Sequence[Point], footprint: Sequence[Point], clearance: float) -> list[Point]:
    """The configuration-space obstacle: ``poly`` minus ``footprint`` (Minkowski), grown by ``clearance``."""
    r = clearance / math.cos(math.pi / _DISC_SIDES) if clearance > 0 else 0.0
    disc = [(r * math.cos(2 * math.pi * k / _DISC_SIDES), r * math.sin(2 * math.pi * k / _DISC_SIDES)) for k in
            range(_DISC_SIDES)] if r > 0 else [(0.0, 0.0)]  # fmt: skip
    return _hull([(px - fx + dx, py - fy + dy) for px, py in poly for fx, fy in footprint for dx, dy in disc])


def _inside(poly: Sequence[Point], p: Point, eps: float = 1e-9) -> bool:
    """Whether ``p`` is strictly inside the counter-clockwise convex polygon."""
    n = len(poly)
    if n < 3:
        return False
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) <= eps:
            return False
    return True


def _segment_hits(poly: Sequence[Point], p: Point, q: Point) -> bool:
    """Whether the segment p-q passes through the interior of the convex polygon (touching its boundary does not).

    Clips the segment against each edge's half-plane (Cyrus-Beck); it hits when a piece of positive length is left.
    """
    if len(poly) < 3:
        return False
    lo, hi = 0.0, 1.0
    dx, dy = q[0] - p[0], q[1] - p[1]
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        ex, ey = b[0] - a[0], b[1] - a[1]
        # inside: cross(e, x - a) > 0 ; along the segment: f(t) = f0 + t * df
        f0 = ex * (p[1] - a[1]) - ey * (p[0] - a[0])
        df = ex * dy - ey * dx
        if abs(df) < 1e-15:
            if f0 <= 1e-12:
                return False
            continue
        t = -f0 / df
        if df > 0:
            lo = max(lo, t)
        else:
            hi = min(hi, t)
        if hi - lo <= 1e-9:
            return False
    return hi - lo > 1e-9


def point_polygon_distance(poly: Sequence[Point], p: Point) -> float:
    """Distance from ``p`` to the convex polygon (0 inside)."""
    if _inside(poly, p, eps=0.0):
        return 0.0
    best = math.inf
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n] if n > 1 else poly[i]
        ex, ey = b[0] - a[0], b[1] - a[1]
        den = ex * ex + ey * ey
        t = 0.0 if den == 0 else min(1.0, max(0.0, ((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / den))
        best = min(best, math.hypot(p[0] - (a[0] + t * ex), p[1] - (a[1] + t * ey)))
    return best


def swept_clearance(
    obj: ObjectDescription, a: Point, b: Point, obstacle: Sequence[Point], headings: Sequence[float]
) -> float:
    """Least distance between the obstacle's outline and the object's footprint swept from centre ``a`` to ``b``.

    The swept footprint is the hull of the footprint at both ends (a translation); sampled at the swept hull's corners
    and along the obstacle's edges, which is exact for the distance between two convex polygons.
    """
    fp = _footprint(obj, headings)
    swept = _hull([(a[0] + x, a[1] + y) for x, y in fp] + [(b[0] + x, b[1] + y) for x, y in fp])
    return _polygon_distance(swept, list(obstacle))


def _polygon_distance(p: Sequence[Point], q: Sequence[Point]) -> float:
    """Distance between two convex polygons (0 when they overlap)."""
    if any(_inside(q, v, eps=0.0) for v in p) or any(_inside(p, v, eps=0.0) for v in q):
        return 0.0
    for i in range(len(p)):
        for j in range(len(q)):
            if _segments_cross(p[i], p[(i + 1) % len(p)], q[j], q[(j + 1) % len(q)]):
                return 0.0
    return min(min(point_polygon_distance(q, v) for v in p), min(point_polygon_distance(p, v) for v in q))


def _segments_cross(a: Point, b: Point, c: Point, d: Point) -> bool:
    def orient(p: Point, q: Point, r: Point) -> float:
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    return o1 * o2 < 0 and o3 * o4 < 0


def _corners(poly: Sequence[Point], yaw: float, offset: float) -> list[Point]:
    """The corners of the rectangle at heading ``yaw`` that holds ``poly``, ``offset`` beyond it on each side.

    Waypoints are taken there rather than at the grown polygon's own (rounded) corners: a path round a rectangle
    then needs two of them, not one per facet of the rounding.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    u = [c * x + s * y for x, y in poly]
    v = [-s * x + c * y for x, y in poly]
    lo_u, hi_u, lo_v, hi_v = min(u) - offset, max(u) + offset, min(v) - offset, max(v) + offset
    return [(c * a - s * b, s * a + c * b) for a, b in ((lo_u, lo_v), (hi_u, lo_v), (hi_u, hi_v), (lo_u, hi_v))]


def headings_of(obj: ObjectDescription, target_yaw: float | None) -> list[float]:
    """The headings the object may take on the way (radians): its own +- the slack, and the target's."""
    yaw = math.radians(obj.yaw_deg)
    out = [yaw - HEADING_SLACK_RAD, yaw, yaw + HEADING_SLACK_RAD]
    return out + ([target_yaw] if target_yaw is not None else [])


def blocked_by(
    d: SceneDescription,
    obj: ObjectDescription,
    goal: Point,
    obstacles: Sequence[ObjectDescription],
    *,
    target_yaw: float | None = None,
) -> tuple[str, ...]:
    """The obstacles the object's swept footprint on the straight way to ``goal`` comes within :data:`CLEARANCE_M`
    of (empty when the way is clear)."""
    start = (float(obj.position[0]), float(obj.position[1]))
    fp = _footprint(obj, headings_of(obj, target_yaw))
    exact = _footprint(obj, [math.radians(obj.yaw_deg)])
    grown = _grown(obstacles, fp, start, goal, exact)
    return tuple(name for name, _, check in grown if _segment_hits(check, start, goal))


def _grown(
    obstacles: Sequence[ObjectDescription], fp: Sequence[Point], start: Point, goal: Point, exact: Sequence[Point]
) -> list[tuple[str, list[Point], list[Point]]]:
    """Per obstacle: its name, its grown polygon, and the polygon legs are checked against: the grown one, or, when
    the start or the goal lies inside it (the object starts or ends near the obstacle), the one of the object's
    ``exact`` footprint (its current heading, no slack) without clearance."""
    out = []
    for b in obstacles:
        poly = outline(b)
        padded = _grow(poly, fp, CLEARANCE_M)
        check = padded
        if _inside(padded, start) or _inside(padded, goal):
            check = _grow(poly, exact, 0.0)
        out.append((b.name, padded, check))
    return out


def find_detour(
    d: SceneDescription,
    obj: ObjectDescription,
    goal: Point,
    obstacles: Sequence[ObjectDescription],
    *,
    target_yaw: float | None = None,
    reach_margin: float = 0.0,
) -> Detour | None:
    """The push path of ``obj`` from where it lies to ``goal`` around ``obstacles``, or None.

    None when the straight way is clear (no detour needed) or when no path of at most :data:`MAX_WAYPOINTS` waypoints
    keeps clear (then the straight push is all there is). See the module docstring for the geometry. Waypoints and the
    pusher keep ``reach_margin`` inside the reach model.
    """

    def within_reach(d: SceneDescription, x: float, y: float) -> bool:
        r = base_distance(d, x, y)
        return MIN_REACH_M + reach_margin <= r <= max_planar_reach(d) - reach_margin

    start = (float(obj.position[0]), float(obj.position[1]))
    fp = _footprint(obj, headings_of(obj, target_yaw))
    grown = _grown(obstacles, fp, start, goal, _footprint(obj, [math.radians(obj.yaw_deg)]))
    blockers = tuple(name for name, _, check in grown if _segment_hits(check, start, goal))
    if not blockers:
        return None
    if any(_inside(check, goal) for _, _, check in grown):
        return None  # the target itself is taken by a body

    x0, x1, y0, y1 = d.table_bounds
    fx = [p[0] for p in fp]
    fy = [p[1] for p in fp]

    def on_table(p: Point) -> bool:
        return x0 <= p[0] + min(fx) and p[0] + max(fx) <= x1 and y0 <= p[1] + min(fy) and p[1] + max(fy) <= y1

    outlines = [outline(b) for b in obstacles]

    def pusher_free(a: Point, b: Point) -> bool:
        length = math.dist(a, b)
        if length < 1e-9:
            return True
        ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
        back = max(-(x * ux + y * uy) for x, y in fp) + PUSHER_BACK_M
        s = (a[0] - back * ux, a[1] - back * uy)
        if not within_reach(d, *s) or not within_reach(d, b[0] - back * ux, b[1] - back * uy):
            return False  # the hand pushes from behind the object: from there to the leg's end it must reach
        return all(point_polygon_distance(o, s) >= CLEARANCE_M for o in outlines)

    def leg_free(a: Point, b: Point) -> bool:
        return not any(_segment_hits(check, a, b) for _, _, check in grown) and pusher_free(a, b)

    nodes: list[Point] = [start, goal]
    for b, (_, padded, _) in zip(obstacles, grown, strict=True):
        for p in _corners(padded, math.radians(b.yaw_deg), CORNER_OFFSET_M):
            if on_table(p) and within_reach(d, *p) and not any(_inside(g, p) for _, g, _ in grown):
                nodes.append(p)

    # Dijkstra over (node, waypoints used); cost = length + WAYPOINT_COST_M per waypoint
    best: dict[tuple[int, int], float] = {(0, 0): 0.0}
    prev_of: dict[tuple[int, int], tuple[int, int]] = {}
    heap: list[tuple[float, int, int]] = [(0.0, 0, 0)]
    edge_cache: dict[tuple[int, int], bool] = {}
    while heap:
        cost, i, k = heapq.heappop(heap)
        if cost > best.get((i, k), math.inf) + 1e-12:
            continue
        if i == 1:
            path = [i]
            state = (i, k)
            while state in prev_of:
                state = prev_of[state]
                path.append(state[0])
            waypoints = tuple(nodes[j] for j in reversed(path[1:-1]))
            return Detour(waypoints=waypoints, blockers=blockers, length_m=cost - WAYPOINT_COST_M * len(waypoints))
        for j in range(1, len(nodes)):
            if j == i:
                continue
            nk = k + (0 if j == 1 else 1)
            if nk > MAX_WAYPOINTS:
                continue
            key = (i, j)  # ordered: the pusher's start depends on the leg's direction
            if key not in edge_cache:
                edge_cache[key] = leg_free(nodes[i], nodes[j])
            if not edge_cache[key]:
                continue
            c = cost + math.dist(nodes[i], nodes[j]) + (0.0 if j == 1 else WAYPOINT_COST_M)
            if c < best.get((j, nk), math.inf) - 1e-12:
                best[(j, nk)] = c
                prev_of[(j, nk)] = (i, k)
                heapq.heappush(heap, (c, j, nk))
    return None
