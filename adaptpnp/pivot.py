"""Pivot geometry shared by the rotate skill (executor) and rotate sampling (twin): tipping a box
90 degrees about one of its bottom edges, and the low fixed stop that lets a push stand it up.

A box lying on the table that is pushed along ``u`` slides unless something holds its leading bottom
edge: with friction coefficient ``mu`` to the table (the product of the two bodies' values, as pybullet
applies it), height ``h`` and extent ``w`` along ``u``, friction alone holds it only when ``mu * h > w / 2``
(:func:`tips_without_stop`; not the Box task's box on the 0.5 table). A **stop** is a fixture that meets
the box's leading face low down within a short gap ahead (:func:`find_stop`): the push slides the box
across the gap, the stop holds its bottom edge, and the box pivots over the stop's near top edge until its
centre of mass passes over it, then falls onto the face that looked along ``u``, on the stop's top if the
stop reaches under it (:func:`stood_up_center`). A fixture taller than a third of the box (a wall) is no
stop: the box's top would hit it.

Pure geometry on the scene spec (no pybullet): fixtures are their boxes (the parts of a compound
fixture, a cylinder's bounding box), so the twin and the executor see the same stops.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import BodySpec, ObjectSpec, SceneSpec
from adaptpnp.geometry import pose_multiply, quat_to_matrix

#: Height above the table at which the probe rays look for a stop's near face, metres.
PROBE_HEIGHT_M = 0.002
#: Widest gap between the box's leading face and a stop that the push closes first, metres.
MAX_STOP_GAP_M = 0.06
#: Fraction of the leading bottom edge whose probes must meet the same stop.
MIN_STOP_COVERAGE = 0.6
#: A stop the stood-up box would land on tilted by more than this (a lip under part of its new face) is refused.
MAX_LANDING_TILT_RAD = math.radians(5.0)


@dataclass(frozen=True)
class Stop:
    """A fixture that holds a box's leading bottom edge while a push stands the box up over it."""

    fixture: str  # the fixture's name
    gap: float  # distance from the box's leading face to the stop's near face along the push, metres
    height: float  # the stop's top above the table at its near edge (highest over the probes), metres
    coverage: float  # fraction of the leading edge's probes that met it
    landing_tilt: float = 0.0  # tilt (radians) of the stood-up box resting on the stop's top and the table

    def balance_angle(self, width: float, height: float) -> float:
        """Tilt (radians) at which the centre of mass of a box ``width`` along the push and ``height`` tall
        passes over the stop's near top edge (its pivot)."""
        return math.atan2(width / 2, max(height / 2 - self.height, 1e-3))


def _boxes(body: BodySpec) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``(centre, rotation matrix, half extents)`` in the world frame of each box making up a body."""
    if body.parts is None:
        return [(np.asarray(body.pose.position), quat_to_matrix(body.pose.orientation), np.asarray(body.size) / 2)]
    out = []
    for part in body.parts:
        pos, q = pose_multiply((body.pose.position, body.pose.orientation), (part.pose.position, part.pose.orientation))
        out.append((np.asarray(pos), quat_to_matrix(q), np.asarray(part.size) / 2))
    return out


def ray_box(origin: np.ndarray, direction: np.ndarray, box: tuple[np.ndarray, np.ndarray, np.ndarray]) -> float | None:
    """Distance along a unit ray to where it enters an oriented box (0 when it starts inside), or None."""
    center, m, half = box
    o = m.T @ (origin - center)
    d = m.T @ direction
    t0, t1 = -math.inf, math.inf
    for i in range(3):
        if abs(d[i]) < 1e-12:
            if abs(o[i]) > half[i]:
                return None
            continue
        a, b = (-half[i] - o[i]) / d[i], (half[i] - o[i]) / d[i]
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    if t1 < max(t0, 0.0):
        return None
    return max(t0, 0.0)


def top_at(fixture: BodySpec, x: float, y: float, below: float) -> float | None:
    """World z of the fixture's highest surface at ``(x, y)`` under height ``below``, or None."""
    best = None
    down = np.array([0.0, 0.0, -1.0])
    for box in _boxes(fixture):
        t = ray_box(np.array([x, y, below]), down, box)
        if t is not None and t > 0.0:
            z = below - t
            best = z if best is None else max(best, z)
    return best


def leading_edge(obj: ObjectSpec, pose: Pose, direction: Sequence[float]) -> tuple[np.ndarray, np.ndarray, float]:
    """Middle of the box's bottom edge on the ``direction`` side (xy), the edge's unit direction (xy) and its length.

    ``direction`` is one of the box's horizontal body axes (either sign), as for a tip.
    """
    m = quat_to_matrix(pose.orientation)
    u = np.asarray(direction, dtype=float)[:2]
    u = u / np.linalg.norm(u)
    dots = [abs(float(m[:2, i] @ u)) for i in range(3)]
    along = int(np.argmax(dots))
    down = int(np.argmax(np.abs(m[2, :])))
    side = 3 - along - down
    center = np.asarray(pose.position[:2], dtype=float)
    edge = center + u * obj.size[along] / 2
    e = m[:2, side] / max(np.linalg.norm(m[:2, side]), 1e-9)
    return edge, e, float(obj.size[side])


def find_stop(
    spec: SceneSpec,
    obj: ObjectSpec,
    pose: Pose,
    direction: Sequence[float],
    *,
    max_height: float,
    probes: int = 7,
    max_gap: float = MAX_STOP_GAP_M,
) -> Stop | None:
    """The fixture that would hold the box's leading bottom edge when pushed along ``direction``, or None.

    Rays at :data:`PROBE_HEIGHT_M` above the table run along the push from ``probes`` points spread over the
    middle 80% of the leading bottom edge; the fixture most of them meet within ``max_gap`` is the candidate.
    It is a stop when it meets at least :data:`MIN_STOP_COVERAGE` of them, its top at every ray's hit lies at
    most ``max_height`` above the table (higher, it is a wall the box's top would hit), and the stood-up box
    would rest on it within :data:`MAX_LANDING_TILT_RAD` of its new face: a step under the whole new face, or
    a lip low and short enough. (A 7.4 mm lip 1.7 cm deep under a 9 cm tall box, 5.8 degrees, sent it on over
    its new face: 180 degrees.)
    """
    table = spec.table.height
    u = np.asarray(direction, dtype=float)[:2]
    u = u / np.linalg.norm(u)
    ray = np.array([u[0], u[1], 0.0])
    edge, e, length = leading_edge(obj, pose, u)
    hits: dict[str, list[tuple[float, np.ndarray]]] = {}
    for s in np.linspace(-0.4, 0.4, probes):
        p = edge + e * s * length
        origin = np.array([p[0], p[1], table + PROBE_HEIGHT_M])
        best: tuple[float, str] | None = None
        for fixture in spec.fixtures:
            for box in _boxes(fixture):
                t = ray_box(origin, ray, box)
                if t is not None and t <= max_gap and (best is None or t < best[0]):
                    best = (t, fixture.name)
        if best is not None:
            hits.setdefault(best[1], []).append((best[0], origin[:2] + u * best[0]))
    if not hits:
        return None
    name, found = max(hits.items(), key=lambda kv: len(kv[1]))
    coverage = len(found) / probes
    if coverage < MIN_STOP_COVERAGE:
        return None
    fixture = next(f for f in spec.fixtures if f.name == name)
    ceiling = table + max_height + 0.5
    tops = [top_at(fixture, *(xy + u * 0.002), below=ceiling) for _, xy in found]
    if any(t is None for t in tops):
        return None
    height = max(float(t) for t in tops if t is not None) - table
    if height > max_height:
        return None
    # the stood-up box's new face reaches from the stop's near face forward by the box's current height: on a
    # step (the stop's top under all of it) it lands flat; on a lip of depth w it rests on the lip's far edge
    # and the table, tilted by atan(height / (box height - w))
    box_height = float(obj.size[int(np.argmax(np.abs(quat_to_matrix(pose.orientation)[2, :])))])
    _, hit = found[len(found) // 2]
    landing_tilt = 0.0
    for d in np.linspace(0.002, box_height - 0.002, 12):
        xy = hit + u * d
        top = top_at(fixture, float(xy[0]), float(xy[1]), below=ceiling)
        if top is None or abs(top - table - height) > 0.001:
            landing_tilt = math.atan2(height, max(box_height - float(d), 1e-3))
            break
    if landing_tilt > MAX_LANDING_TILT_RAD:
        return None
    return Stop(fixture=name, gap=max(t for t, _ in found), height=height, coverage=coverage, landing_tilt=landing_tilt)


def stood_up_center(obj: ObjectSpec, pose: Pose, direction: Sequence[float], stop: Stop | None) -> tuple[float, float]:
    """Where (xy) the box's centre lands after standing up toward ``direction`` over ``stop``.

    Its new bottom face reaches forward from the pivot (the stop's near face, or the leading edge without a
    stop) by the box's current height, so the centre lands half that ahead of the pivot.
    """
    edge, _, _ = leading_edge(obj, pose, direction)
    u = np.asarray(direction, dtype=float)[:2]
    u = u / np.linalg.norm(u)
    m = quat_to_matrix(pose.orientation)
    height = float(obj.size[int(np.argmax(np.abs(m[2, :])))])
    pivot = edge + u * (stop.gap if stop is not None else 0.0)
    c = pivot + u * height / 2
    return float(c[0]), float(c[1])


def tips_without_stop(friction: float, height: float, width: float, margin: float = 1.0) -> bool:
    """Whether friction alone holds the leading edge of a box ``height`` tall pushed at most at its top:
    ``friction * height > margin * width / 2``.

    Measured with the rotate skill standing the lying Box (9 cm) up along its 12 cm axis, no stop: table x box
    friction 0.75 and 1.0 stood it up (2/2 each), 0.5 slid it 30 cm.
    """
    return friction * height > margin * width / 2


__all__ = ["Stop", "find_stop", "leading_edge", "ray_box", "stood_up_center", "tips_without_stop", "top_at"]
