"""Push sub-goals against a fixture: the object resting on one of the fixture's faces, as a push leaves it.

A step like ``push(card, place="wall")`` names a fixture. Pushing a thin object into a fixture does not
leave it lying on the table at the anchor: its front edge rides up the fixture's face (a wall's chamfer, a
ramp) or it tips over an edge against it (a slot's backstop), and it comes to rest *on that face*. The
candidates here are drawn in that family, then settled like any other candidate
(:meth:`services.twin.settle.TwinWorld.evaluate`):

1. **Faces.** Every face of every box fixture joined to the named one (:func:`fixture_group`) that a push
   along the table can bring the object onto: not facing down (normal z > -0.1), not horizontal (normal
   z < 0.95: lying on top of a fixture is not what a push leaves), at least 1 cm in both extents, facing the
   object (its centre is on the outer side of the face's plane), within :data:`FACE_REACH_M` of the
   anchor, and not covered by another fixture of the group (a wall's face behind its chamfer). The table's
   own side faces count too when the anchor lies beyond one (a card pushed over the edge into a slot stands
   against the table's face).
2. **Orientation.** The object's face that is down now is laid against the fixture's face (its outward
   normal turned to the fixture face's inward normal), and of its two other axes the one most aligned with
   the push (the horizontal direction into the face) points up the face (along the face's steepest ascent):
   the edge that leads the push is the one that rode up. When the other horizontal axis is the longer one (the
   object lies across the face, as a card before a turned wall), candidates with the longer axis leading are
   drawn too, after the others (the push turns the object on the table first; a longer leading side stands it
   higher up the face, clear of the fixture's top for a grasp); the ranking's grasp check decides. Candidates
   after the first of each (face, axis) turn about the face normal by up to ``min(yaw_range_rad, 5 degrees)``
   (a push does not turn an object that is up on a fixture; it aligns the heading on the table before).
3. **Position.** Across the face: where the object is now (its centre projected on the face's horizontal
   direction), plus up to ``position_radius_m`` for later candidates, kept on the face. Up the face: the
   object's lowest point on the support under it (the table, or a fixture other than the face's own, like a
   slot's floor), plus, for later candidates, up to the face's height (whether it stays up there is for the
   simulation to say: on a slippery chamfer it slides back down, on a grippy ramp it stays).

Candidate ``k`` uses pair ``k mod F`` of the (face, leading axis) pairs; candidates ``0..F-1`` are the unjittered ones.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.plan import Primitive
from adaptpnp.contracts.scene import FixtureSpec, SceneSpec, Shape
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import box_corners, matrix_to_quat, quat_from_axis_angle, quat_to_matrix
from services.twin.candidates import candidate_rng
from services.twin.scene import current_poses, supports_under
from services.twin.types import Placement

#: A face farther than this from the anchor (distance to the face's rectangle) is not the one meant.
FACE_REACH_M = 0.10
#: Faces narrower than this in either extent (a thin plate's edges) are skipped.
FACE_MIN_EXTENT_M = 0.01
#: A face with another fixture of its group less than this in front of its centre is covered, metres.
FACE_CLEAR_M = 0.03
#: Gap left between the object and the face at placement, metres.
FACE_GAP_M = 0.0005
#: The object's centre stays this far below the face's top edge.
FACE_TOP_MARGIN_M = 0.02
#: Largest turn about the face normal of a jittered candidate.
FACE_TURN_MAX_RAD = math.radians(5.0)


def fixture_group(spec: SceneSpec, name: str) -> set[str]:
    """The fixture ``name`` and every fixture joined to it (bounding boxes within 1 mm), transitively."""
    boxes = {}
    for f in spec.fixtures:
        c = box_corners(f.pose.position, f.pose.orientation, f.size)
        boxes[f.name] = (c.min(axis=0) - 0.001, c.max(axis=0) + 0.001)
    group, frontier = {name}, [name]
    while frontier:
        lo, hi = boxes[frontier.pop()]
        for other, (olo, ohi) in boxes.items():
            if other not in group and bool(np.all(lo <= ohi)) and bool(np.all(olo <= hi)):
                group.add(other)
                frontier.append(other)
    return group


def place_fixture(request: SampleRequest) -> str | None:
    """The fixture the step's ``params["place"]`` names, if it names one."""
    place = request.step.params.get("place")
    names = {f.name for f in request.scene.fixtures}
    return place if isinstance(place, str) and place in names else None


@dataclass(frozen=True)
class Face:
    """One planar face of a box fixture, in world coordinates."""

    fixture: str
    centre: np.ndarray  #: centre of the face
    normal: np.ndarray  #: outward unit normal
    up: np.ndarray  #: unit direction of steepest ascent within the face
    across: np.ndarray  #: unit horizontal direction within the face (normal x up)
    half_up: float  #: half extent of the face along ``up``
    half_across: float  #: half extent of the face along ``across``

    def distance(self, point: Sequence[float]) -> float:
        """Distance from ``point`` to the face's rectangle."""
        d = np.asarray(point, dtype=float) - self.centre
        a = float(np.clip(d @ self.up, -self.half_up, self.half_up))
        b = float(np.clip(d @ self.across, -self.half_across, self.half_across))
        return float(np.linalg.norm(d - a * self.up - b * self.across))


def box_faces(f: FixtureSpec) -> list[Face]:
    """The six faces of a box fixture (other shapes have none here)."""
    if f.shape is not Shape.box:
        return []
    m = quat_to_matrix(f.pose.orientation)
    pos = np.asarray(f.pose.position, dtype=float)
    out = []
    for i in range(3):
        for sign in (1.0, -1.0):
            n = sign * m[:, i]
            others = [j for j in range(3) if j != i]
            z = np.array([0.0, 0.0, 1.0])
            up = z - (z @ n) * n
            if np.linalg.norm(up) < 1e-6:  # horizontal face: "up" is undefined; any in-plane axis
                up = m[:, others[0]].copy()
            up /= np.linalg.norm(up)
            across = np.cross(n, up)
            half = [f.size[j] / 2 for j in others]
            # the face's extent along up/across: project its rectangle's half axes
            half_up = sum(abs(float(m[:, j] @ up)) * h for j, h in zip(others, half, strict=True))
            half_across = sum(abs(float(m[:, j] @ across)) * h for j, h in zip(others, half, strict=True))
            out.append(Face(f.name, pos + n * f.size[i] / 2, n, up, across, half_up, half_across))
    return out


def faces_for(request: SampleRequest, fixture: str, object_centre: Sequence[float]) -> list[Face]:
    """The faces of the fixture group a push can bring the object onto (see the module docstring)."""
    group = fixture_group(request.scene, fixture)
    centre = np.asarray(object_centre, dtype=float)
    fixtures = [f for f in request.scene.fixtures if f.name in group]
    out = []
    for f in fixtures:
        if f.name not in group:
            continue
        for face in box_faces(f):
            if not (-0.1 < face.normal[2] < 0.95):
                continue
            if min(face.half_up, face.half_across) * 2 < FACE_MIN_EXTENT_M:
                continue
            if float((centre - face.centre) @ face.normal) <= 0.0:
                continue
            if face.distance(request.anchor) > FACE_REACH_M:
                continue
            if any(_segment_hits_box(face.centre, face.normal, FACE_CLEAR_M, g) for g in fixtures if g.name != f.name):
                continue  # another fixture covers it (a wall's face behind its chamfer)
            out.append(face)
    # the table's own side faces, when the anchor lies beyond one (a card pushed over the edge into a slot comes to
    # stand against the table's face): the object is on the table, so "facing" is judged from the anchor
    anchor = np.asarray(request.anchor, dtype=float)
    for face in box_faces(table_box(request.scene)):
        if abs(float(face.normal[2])) > 0.1 or float((anchor - face.centre) @ face.normal) <= 0.0:
            continue
        if face.distance(request.anchor) > FACE_REACH_M:
            continue
        out.append(face)
    return out


def table_box(spec: SceneSpec) -> FixtureSpec:
    """The table top as a box (its side faces are faces an object can come to rest against past its edge)."""
    t = spec.table
    return FixtureSpec(
        name="table",
        shape=Shape.box,
        size=(t.size[0], t.size[1], t.thickness),
        pose=Pose(position=(t.center[0], t.center[1], t.height - t.thickness / 2)),
    )


def _segment_hits_box(start: np.ndarray, direction: np.ndarray, length: float, box: FixtureSpec) -> bool:
    """Whether the segment from ``start`` along unit ``direction`` for ``length`` crosses the box fixture (slabs)."""
    m = quat_to_matrix(box.pose.orientation)
    o = m.T @ (start - np.asarray(box.pose.position, dtype=float))
    d = m.T @ direction
    lo, hi = 1e-4, length
    for i in range(3):
        h = box.size[i] / 2
        if abs(d[i]) < 1e-12:
            if abs(o[i]) > h:
                return False
            continue
        t1, t2 = sorted(((-h - o[i]) / d[i], (h - o[i]) / d[i]))
        lo, hi = max(lo, t1), min(hi, t2)
        if lo > hi:
            return False
    return True


def _support_below(request: SampleRequest, face: Face, x: float, y: float) -> float | None:
    """Top of the highest support under ``(x, y)`` below the face's top edge, other than the face's own body."""
    top_edge = float(face.centre[2] + face.half_up * face.up[2])
    tops = [top for name, top in supports_under(request.scene, x, y) if name != face.fixture and top < top_edge - 0.005]
    return max(tops) if tops else None


def leading_axes(current_q: Sequence[float], face: Face, size: Sequence[float] | None = None) -> list[int]:
    """The body axes that may lead the push up ``face``: the one most aligned with the push, then, when ``size`` is
    given and the other horizontal axis is longer, that one too (see the module docstring, step 2)."""
    m = quat_to_matrix(current_q)
    i_down = int(np.argmax(np.abs(m[2, :])))
    push = -face.normal.copy()
    push[2] = 0.0
    push /= max(np.linalg.norm(push), 1e-9)
    others = sorted((j for j in range(3) if j != i_down), key=lambda j: -abs(float(m[:, j] @ push)))
    if size is not None and float(size[others[1]]) > float(size[others[0]]) + 1e-6:
        return others
    return others[:1]


def against_orientation(current_q: Sequence[float], face: Face, lead: int | None = None) -> np.ndarray:
    """Rotation matrix of the object laid on ``face`` (see the module docstring, step 2); ``lead`` is the body axis
    that points up the face (default: the one most aligned with the push)."""
    m = quat_to_matrix(current_q)
    i_down = int(np.argmax(np.abs(m[2, :])))
    down_b = np.zeros(3)
    down_b[i_down] = -math.copysign(1.0, m[2, i_down])  # body axis pointing down now
    push = -face.normal.copy()
    push[2] = 0.0
    push /= max(np.linalg.norm(push), 1e-9)
    j_up = leading_axes(current_q, face)[0] if lead is None else lead
    up_b = np.zeros(3)
    up_b[j_up] = math.copysign(1.0, float(m[:, j_up] @ push))  # body axis leading the push
    body = np.column_stack([down_b, up_b, np.cross(down_b, up_b)])
    world = np.column_stack([-face.normal, face.up, np.cross(-face.normal, face.up)])
    return world @ body.T


def _place_on(
    request: SampleRequest, face: Face, rot: np.ndarray, lateral: float, extra: float, support: float | None
) -> tuple[np.ndarray, float] | None:
    """Centre of the object at orientation ``rot`` on ``face``, ``lateral`` across it, its lowest point
    ``extra`` above the support under it (found here when ``support`` is None); and that support's top."""
    obj = request.scene.object(request.step.object or "")
    half = np.asarray(obj.size, dtype=float) / 2
    h_normal = float(np.abs(face.normal @ rot) @ half)
    h_across = float(np.abs(face.across @ rot) @ half)
    room = max(0.0, face.half_across - h_across)
    lateral = float(np.clip(lateral, -room, room))
    centre = face.centre + face.normal * (h_normal + FACE_GAP_M) + face.across * lateral
    corners = box_corners(tuple(centre), matrix_to_quat(rot), obj.size)
    low = corners[int(np.argmin(corners[:, 2]))]
    if support is None:
        support = _support_below(request, face, float(low[0]), float(low[1]))
    if support is None:
        return None
    down = (support + FACE_GAP_M - float(low[2])) / float(face.up[2])  # lowest point on the support
    shift = down + extra / float(face.up[2])
    # raised, keep the centre on the face: a push brings the object up the face, not over its top edge
    rise = float((centre - face.centre) @ face.up)
    shift = max(down, min(shift, face.half_up - FACE_TOP_MARGIN_M - rise))
    return centre + face.up * shift, support


def generate_against(request: SampleRequest, sample_ids: Sequence[int], fixture: str) -> list | None:
    """Placements of the step's object resting on the faces of ``fixture`` (None when no face qualifies)."""
    assert request.step.object is not None and request.step.primitive is Primitive.push
    obj = request.scene.object(request.step.object)
    current = current_poses(request)[obj.name]
    lateral0 = np.asarray(current.position, dtype=float)
    usable: list[tuple[Face, np.ndarray, float]] = []
    faces = [f for f in faces_for(request, fixture, current.position) if f.up[2] >= 0.05]
    # every face with the most aligned axis leading first; then, where the other is longer, with that one leading
    # (it stands the object higher up the face: a card turned across a wall has its long side leading again)
    for rank in (0, 1):
        for face in faces:
            axes = leading_axes(current.orientation, face, obj.size)
            if rank >= len(axes):
                continue
            rot = against_orientation(current.orientation, face, axes[rank])
            placed = _place_on(request, face, rot, float((lateral0 - face.centre) @ face.across), 0.0, None)
            if placed is not None:
                usable.append((face, rot, placed[1]))
    if not usable:
        return None
    turn_max = min(float(request.yaw_range_rad), FACE_TURN_MAX_RAD)
    out = []
    for k in sample_ids:
        face, rot, support = usable[k % len(usable)]
        lateral = float((lateral0 - face.centre) @ face.across)
        extra = 0.0
        if k >= len(usable):
            u = candidate_rng(request.seed, k).random(3)
            rot = quat_to_matrix(quat_from_axis_angle(face.normal, turn_max * (2.0 * u[0] - 1.0))) @ rot
            lateral += float(request.position_radius_m) * (2.0 * u[1] - 1.0)
            extra = float(u[2]) * 2.0 * face.half_up * float(face.up[2])
        placed = _place_on(request, face, rot, lateral, extra, support)
        assert placed is not None  # the support is given
        q = matrix_to_quat(rot)
        out.append(
            Placement(
                int(k),
                (float(placed[0][0]), float(placed[0][1]), float(placed[0][2])),
                (float(q[0]), float(q[1]), float(q[2]), float(q[3])),
            )
        )
    return out


__all__ = [
    "FACE_REACH_M",
    "Face",
    "against_orientation",
    "box_faces",
    "faces_for",
    "fixture_group",
    "generate_against",
    "leading_axes",
    "place_fixture",
]
