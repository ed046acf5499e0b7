"""The planner's reach model: which points of the table top the arm can work at, read off the scene description.

The planner has no arm and no kinematics service; it has the description, whose text states where the robot base
stands ('the robot base stands at (x, y)', :func:`robot_base_xy`). The model is the Panda's own reach cut (the
executor's IK refuses a hand farther than :data:`SHOULDER_REACH_M` from the shoulder, :data:`SHOULDER_HEIGHT_M` above
the base; both copied from :mod:`adaptpnp.panda`, which loads pybullet and the planner service does not, and a test
keeps them equal) for a hand working just above the table (tool centre point :data:`HAND_HEIGHT_M` over the top; the
base stands at the table's height in the project's scenes, and the description states no base z), 0.886 m
horizontally, capped at Franka's stated reach of the Panda, :data:`PANDA_REACH_M` (0.855 m); and no closer than
:data:`MIN_REACH_M` to the base, where the arm's own links stand. With the defaults a table point is within reach
between 0.25 and 0.855 m from the base (horizontally).

Every place the planner picks (a fixture's side, a staging spot) is checked against it; a place with no reachable
option is refused with a message saying how far the nearest option is. (The table edge keeps its own measured
bound, ``grounding.EDGE_REACH_M``.)
"""

from __future__ import annotations

import math
import re

from adaptpnp.contracts import ObjectDescription, SceneDescription
from services.planner.offline.footprints import footprint_point, planar_box

#: :data:`adaptpnp.panda.MAX_REACH_M`: the farthest a hand position may lie from the shoulder, metres.
SHOULDER_REACH_M = 0.94
#: :data:`adaptpnp.panda.SHOULDER_HEIGHT_M`: the shoulder (joint 2) this far above the base, metres.
SHOULDER_HEIGHT_M = 0.333

#: The hand's tool centre point this far above the table top at a place (a push's fingertips at a few centimetres).
HAND_HEIGHT_M = 0.02
#: Franka's stated maximum reach of the Panda (its datasheet), metres from the base axis.
PANDA_REACH_M = 0.855
#: No place closer than this to the robot base (horizontally): the arm's base and first links stand there.
MIN_REACH_M = 0.25

_ROBOT_BASE_RE = re.compile(r"robot base stands at \(\s*(-?\d+(?:\.\d+)?),\s*(-?\d+(?:\.\d+)?)\s*\)")


def robot_base_xy(d: SceneDescription) -> tuple[float, float]:
    """The robot base's (x, y) as the description's text states it ('the robot base stands at (x, y)'), else (0, 0)."""
    m = _ROBOT_BASE_RE.search(d.text)
    return (float(m.group(1)), float(m.group(2))) if m else (0.0, 0.0)


def max_planar_reach(d: SceneDescription) -> float:
    """The farthest a table point may lie from the base (horizontally) in the reach model, metres."""
    rise = SHOULDER_HEIGHT_M - HAND_HEIGHT_M
    return min(PANDA_REACH_M, math.sqrt(max(0.0, SHOULDER_REACH_M**2 - rise**2)))


def base_distance(d: SceneDescription, x: float, y: float) -> float:
    """Horizontal distance of (x, y) from the robot base, metres."""
    bx, by = robot_base_xy(d)
    return math.hypot(x - bx, y - by)


def within_reach(d: SceneDescription, x: float, y: float) -> bool:
    """Whether the table point (x, y) is within the reach model (between :data:`MIN_REACH_M` and
    :func:`max_planar_reach` from the base)."""
    r = base_distance(d, x, y)
    return MIN_REACH_M <= r <= max_planar_reach(d)


def reach_note(d: SceneDescription, x: float, y: float) -> str:
    """Why (x, y) is out of reach, in words (empty when it is within)."""
    r = base_distance(d, x, y)
    bx, by = robot_base_xy(d)
    if r > max_planar_reach(d):
        return (
            f"({x:.3f}, {y:.3f}) is {r:.3f} m from the robot base at ({bx:.2f}, {by:.2f}), beyond the arm's "
            f"{max_planar_reach(d):.2f} m reach at the table"
        )
    if r < MIN_REACH_M:
        return (
            f"({x:.3f}, {y:.3f}) is {r:.3f} m from the robot base at ({bx:.2f}, {by:.2f}), inside the "
            f"{MIN_REACH_M:.2f} m the arm's own links occupy"
        )
    return ""


def fixture_foot(
    d: SceneDescription, f: ObjectDescription, x: float, y: float, *, clearance: float, per_side: int = 40
) -> tuple[tuple[float, float, float, str], bool]:
    """Where to put an anchor at the fixture's foot for an object at (x, y): ``((wx, wy, normal, face), reachable)``.

    The point of the footprint boundary nearest (x, y) (:func:`footprint_point`) when the anchor ``clearance`` out
    from it is within reach; else the nearest such point of a face turned toward the object (outward normal toward
    (x, y), so the object is not pushed round the fixture) whose anchor is, sampled ``per_side`` points a side; else
    the nearest point, with ``reachable`` False.
    """
    wx, wy, normal, face = footprint_point(f, x, y)
    if within_reach(d, wx + clearance * math.cos(normal), wy + clearance * math.sin(normal)):
        return (wx, wy, normal, face), True
    hx, hy, yaw = planar_box(f)
    c, sn = math.cos(yaw), math.sin(yaw)
    sides = {"+x": ((hx, -hy), (hx, hy), (1.0, 0.0)), "-x": ((-hx, -hy), (-hx, hy), (-1.0, 0.0)),
             "+y": ((-hx, hy), (hx, hy), (0.0, 1.0)), "-y": ((-hx, -hy), (hx, -hy), (0.0, -1.0))}  # fmt: skip
    best: tuple[float, tuple[float, float, float, str]] | None = None
    for name, ((ax, ay), (bx, by), (nx, ny)) in sides.items():
        wnx, wny = c * nx - sn * ny, sn * nx + c * ny
        for i in range(per_side + 1):
            t = i / per_side
            lx, ly = ax + t * (bx - ax), ay + t * (by - ay)
            px, py = f.position[0] + c * lx - sn * ly, f.position[1] + sn * lx + c * ly
            if (x - px) * wnx + (y - py) * wny <= 0:
                continue  # a face turned away from the object
            if not within_reach(d, px + clearance * wnx, py + clearance * wny):
                continue
            dist = math.hypot(px - x, py - y)
            if best is None or dist < best[0] - 1e-9:
                best = (dist, (px, py, math.atan2(wny, wnx), name))
    if best is None:
        return (wx, wy, normal, face), False
    return best[1], True
