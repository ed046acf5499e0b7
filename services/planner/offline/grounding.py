"""Offline region reasoning and 2D grounding: each place word becomes a described region and a pixel.

Region reasoning works from the scene description (no image, no depth): each place word becomes a
positional description and a 3D anchor point; 2D grounding projects the anchor into the image with the
observation's camera. The gateway back-projects the pixel through the depth image, so what counts is the
pixel: every anchor is chosen on a surface the camera sees (the table top), a little away from a boundary,
so the pixel's depth is that surface and not the background.

Place words (:data:`PLACES`): ``"target"`` (the target pose or region), ``"nearest table edge"`` (an
overhang at the table edge nearest the object), ``"toward target"`` (a point between the object and its
target, inside the arm's reach), ``"nearest fixture"`` (against the static fixture nearest the object),
``"aside"`` (a free spot near the object, out of the way of the task's object on its way to its target: for an
object in the way, :func:`aside_region`), ``"waypoint"`` (the next corner of a push path around what blocks the
straight way to the target: :func:`waypoint_region`), and the name of any fixture of the scene.

Reach decides every place but the target (the user's): the table edge point, the fixture's side and the
staging point are the nearest the arm reaches (:mod:`services.planner.offline.reach`: the table edge within
:data:`EDGE_REACH_M` of the base, the others within the reach model); a place with no reachable option is refused
with ``PlannerError(invalid_request)`` saying how far it is (:func:`place_refusal` asks without raising).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

from adaptpnp.camera import project
from adaptpnp.contracts import ErrorCode, ObjectDescription, Observation, SceneDescription, ViewName
from adaptpnp.contracts.grounding import GroundRequest, GroundResponse
from adaptpnp.contracts.observation import camera_spec, view_of, views_of
from adaptpnp.geometry import quat_from_yaw, segment_box_entry
from services.planner.base import PlannerError, check_place, fixture_names
from services.planner.offline.detour import CLEARANCE_M as DETOUR_CLEARANCE_M
from services.planner.offline.detour import MAX_WAYPOINTS
from services.planner.offline.footprints import footprint_distance, in_footprint
from services.planner.offline.reach import (
    MIN_REACH_M,
    fixture_foot,
    reach_note,
    robot_base_xy,
    within_reach,
)
from services.planner.offline.scene_facts import Scene, fmt

#: Place words of the offline planner's plans, with what they mean (:func:`offline_ground` grounds them).
PLACES: dict[str, str] = {
    "target": "the target pose (or region) of the object",
    "nearest table edge": "a pose overhanging the table edge nearest the object, so a gripper can reach under it",
    "toward target": "a pose between the object and its target, inside the arm's reach",
    "nearest fixture": "against the static fixture nearest the object (tilt about the contact edge)",
    "aside": "a free spot near the object, out of the way of the task's object and its target, inside the arm's reach",
    "waypoint": "the next corner of a push path to the target around what blocks the straight way, inside the arm's "
    "reach (the target itself once the way is clear)",
}

#: The table-edge anchor sits this far inside the table's boundary on the table top: a pixel exactly on the
#: boundary can round onto the background (no depth) or the slab's side. 1.5 cm is about 3 px of the default
#: camera (4.5 mm per pixel at 1.25 m).
EDGE_INSET_M = 0.015
#: An edge whose line passes this close to the robot base is the arm's own edge and never the "nearest table
#: edge": an object overhanging there sits in the arm's base, inside its minimum reach.
ROBOT_EDGE_CLEARANCE_M = 0.2
#: A fixture anchor sits this far outside the fixture's footprint, on the table in front of the face toward the
#: object: the face's foot itself is the fixture's edge in a top-down image.
FIXTURE_CLEARANCE_M = 0.01
#: "toward target": the anchor is at least this fraction of the way from the object to its target ...
TOWARD_MIN_FRACTION = 0.5
#: ... and further if needed to be within this distance of the robot base (a comfortable table-height reach of the
#: Panda, whose nominal reach is 0.855 m).
REACH_M = 0.7
#: "nearest table edge": an edge point farther than this from the robot base is out of reach (every trial ended
#: ``out_of_reach``, issue 12); the nearest edge point within it is chosen instead. Not the Panda's nominal 0.855 m:
#: the Book task's push out of its shelf toward its +x edge, 0.986 m away, succeeds (the twin keeps only
#: sub-goals the arm reaches, short of the edge), and at 0.8 m the Book went sideways into its row (0/10).
EDGE_REACH_M = 1.0
#: "aside": spots this far (centre to centre) from the object pushed aside, the nearest ring with a free spot wins,
#: metres; :data:`ASIDE_DIRECTIONS` directions on each ring ...
ASIDE_DISTANCES_M = (0.12, 0.16, 0.2, 0.25, 0.3)
ASIDE_DIRECTIONS = 16
#: ... a spot keeps the object's footprint circle this far from every other body and from the corridor the task's
#: object sweeps to its target, and the pusher's start (behind the object, :data:`ASIDE_PUSHER_M` back) free, metres.
ASIDE_CLEARANCE_M = 0.03
ASIDE_PUSHER_M = 0.06


@dataclass(frozen=True)
class GroundedRegion:
    """A grounded region: what it is in words, and the world point that stands for it."""

    text: str
    anchor: tuple[float, float, float]
    reasoning: str


def table_edge_region(s: Scene) -> GroundedRegion:
    """The table edge nearest the object's centre within the arm's reach, skipping the edge the arm stands at.

    The anchor is the point of that edge straight across from the object's centre (the foot of the
    perpendicular from the centre to the edge line), moved :data:`EDGE_INSET_M` inside the boundary
    on the table top. It is the edge point, not a placement: the twin samples object poses around it
    and its feasibility filter keeps those that rest overhanging the edge without falling.
    """
    d = s.d
    x, y, _ = s.obj.position
    x0, x1, y0, y1 = d.table_bounds
    bx, by = robot_base_xy(d)
    gaps = {"-x": x - x0, "+x": x1 - x, "-y": y - y0, "+y": y1 - y}
    lines = {"-x": ("x", x0), "+x": ("x", x1), "-y": ("y", y0), "+y": ("y", y1)}

    def robot_edge(side: str) -> bool:
        axis, value = lines[side]
        along, lo, hi = (by, y0, y1) if axis == "x" else (bx, x0, x1)
        across = bx if axis == "x" else by
        return abs(across - value) <= ROBOT_EDGE_CLEARANCE_M and lo <= along <= hi

    sides = [k for k in gaps if not robot_edge(k)] or list(gaps)
    inset = EDGE_INSET_M
    cx = min(max(x, x0 + inset), x1 - inset)
    cy = min(max(y, y0 + inset), y1 - inset)
    straight = {
        "-x": (x0 + inset, cy),
        "+x": (x1 - inset, cy),
        "-y": (cx, y0 + inset),
        "+y": (cx, y1 - inset),
    }

    def reachable_point(side: str) -> tuple[float, float, float] | None:
        """The edge point to aim for and the cost (push distance): straight across, or slid along the edge
        toward the base until within :data:`EDGE_REACH_M`; None when no point of that edge is in reach."""
        px, py = straight[side]
        if math.hypot(px - bx, py - by) <= EDGE_REACH_M:
            return px, py, gaps[side]
        axis_x = side in ("-x", "+x")  # the edge runs along y for the x edges
        fixed, free, base_free = (px, py, by) if axis_x else (py, px, bx)
        base_fixed = bx if axis_x else by
        half = EDGE_REACH_M**2 - (fixed - base_fixed) ** 2
        if half <= 0:
            return None
        lo, hi = (y0 + inset, y1 - inset) if axis_x else (x0 + inset, x1 - inset)
        lo, hi = max(lo, base_free - math.sqrt(half)), min(hi, base_free + math.sqrt(half))
        if lo > hi:
            return None
        slid = min(max(free, lo), hi)
        pt = (fixed, slid) if axis_x else (slid, fixed)
        return pt[0], pt[1], math.hypot(pt[0] - x, pt[1] - y)

    options = {k: reachable_point(k) for k in sides}
    reach = {k: v for k, v in options.items() if v is not None}
    if not reach:
        near = min(math.hypot(straight[k][0] - bx, straight[k][1] - by) for k in sides)
        raise PlannerError(
            ErrorCode.invalid_request,
            f"no point of the table edges ({', '.join(sides)}) is within the arm's {EDGE_REACH_M:.2f} m reach of the "
            f"robot base at ({bx:.2f}, {by:.2f}) (the nearest across from '{s.name}' is {near:.3f} m away); "
            "use another place word",
        )
    side = min(reach, key=lambda k: (reach[k][2], k))
    point = reach[side][:2]
    unreachable = sorted(k for k, v in options.items() if v is None or v[:2] != straight[k])
    anchor = (float(point[0]), float(point[1]), float(d.table_top_z))
    skipped = sorted(set(gaps) - set(sides))
    text = (
        f"the nearest table edge to the {s.name} (the {side} edge, {gaps[side]:.3f} m from its centre), "
        "on the table top"
    )
    reasoning = (
        f"'{s.name}' is at {fmt(s.obj.position)}; its distances to the table edges are "
        + ", ".join(f"{k}: {v:.3f} m" for k, v in gaps.items())
        + (f" (the {', '.join(skipped)} edge is where the arm stands, skipped)" if skipped else "")
        + (
            f"; straight across, the {', '.join(unreachable)} edge is beyond the arm's {EDGE_REACH_M:.2f} m reach"
            if unreachable
            else ""
        )
        + f". The nearest reachable is {side}; the anchor is "
        + (
            "the edge point straight across from its centre"
            if tuple(point) == straight[side]
            else "its nearest point in reach"
        )
        + f", {100 * inset:.1f} cm inside the edge: {fmt(anchor)}."
    )
    return GroundedRegion(text, anchor, reasoning)


def fixture_region(s: Scene, fixture: ObjectDescription, *, nearest: bool = False) -> GroundedRegion:
    """The foot of a fixture on the side facing the object, where the arm reaches.

    The anchor is the point of the fixture's footprint boundary nearest the object's centre, moved
    :data:`FIXTURE_CLEARANCE_M` outward (toward the object) and put at table height: a point on the
    table top in front of that face, which a top-down camera sees. When that point is out of the arm's
    reach, the nearest point of a face toward the object that is within it (:func:`reach.fixture_foot`);
    ``PlannerError(invalid_request)`` when none is.
    """
    x, y, _ = s.obj.position
    (wx, wy, normal, face), reachable = fixture_foot(s.d, fixture, x, y, clearance=FIXTURE_CLEARANCE_M)
    ax = wx + FIXTURE_CLEARANCE_M * math.cos(normal)
    ay = wy + FIXTURE_CLEARANCE_M * math.sin(normal)
    if not reachable:
        raise PlannerError(
            ErrorCode.invalid_request,
            f"no side of '{fixture.name}' toward '{s.name}' is within the arm's reach: its nearest foot "
            f"{reach_note(s.d, ax, ay)}; use another fixture or place word",
        )
    anchor = (float(ax), float(ay), float(s.d.table_top_z))
    dist = math.hypot(wx - x, wy - y)
    nearest_point = math.isclose(dist, footprint_distance(fixture, x, y), abs_tol=1e-9)
    which = "the nearest fixture, " if nearest else ""
    text = f"the foot of {which}the {fixture.name}, on its {face} face toward the {s.name}, on the table top"
    reasoning = (
        f"'{fixture.name}' ({fixture.shape} {fixture.size_m[0]:.3f} x {fixture.size_m[1]:.3f} x "
        f"{fixture.size_m[2]:.3f} m at {fmt(fixture.position)}, heading {fixture.yaw_deg:.0f} deg) is {dist:.3f} m "
        f"from '{s.name}' at its {face} face; the anchor is the nearest point of its footprint"
        + ("" if nearest_point else " within the arm's reach (its nearest point is out of reach)")
        + f", {100 * FIXTURE_CLEARANCE_M:.0f} cm out toward the object at table height: {fmt(anchor)}."
    )
    return GroundedRegion(text, anchor, reasoning)


def toward_target_region(s: Scene) -> GroundedRegion:
    """A point part-way from the object to its target: at least half way, further if that brings it into reach.

    The fraction is the smallest in [:data:`TOWARD_MIN_FRACTION`, 1] that puts the point within :data:`REACH_M`
    of the robot base and outside the arm's own base (:data:`reach.MIN_REACH_M`); if none does, the one nearest
    the base outside it. The point is kept on the table, at least half the object's smaller extent inside the
    boundary. ``PlannerError(invalid_request)`` when the point is outside the reach model (:mod:`reach`).
    """
    tp = s.target_point()
    if tp is None:
        raise PlannerError(
            ErrorCode.invalid_request,
            "place 'toward target' needs a target pose or region in the scene description; use another place word",
        )
    d = s.d
    x, y, _ = s.obj.position
    bx, by = robot_base_xy(d)
    fractions = [TOWARD_MIN_FRACTION + (1 - TOWARD_MIN_FRACTION) * i / 50 for i in range(51)]

    def at(t: float) -> tuple[float, float]:
        return x + t * (tp[0] - x), y + t * (tp[1] - y)

    def base_gap(t: float) -> float:
        return math.hypot(at(t)[0] - bx, at(t)[1] - by)

    outside = [t for t in fractions if base_gap(t) >= MIN_REACH_M] or fractions
    reach = [t for t in outside if base_gap(t) <= REACH_M]
    t = reach[0] if reach else min(outside, key=base_gap)
    px, py = at(t)
    x0, x1, y0, y1 = d.table_bounds
    margin = min(min(s.horizontal_extents()) / 2, (x1 - x0) / 2, (y1 - y0) / 2)
    px, py = min(max(px, x0 + margin), x1 - margin), min(max(py, y0 + margin), y1 - margin)
    if not within_reach(d, px, py):
        raise PlannerError(
            ErrorCode.invalid_request,
            f"no point from '{s.name}' toward its target is within the arm's reach: the nearest, {100 * t:.0f}% of "
            f"the way, {reach_note(d, px, py)}; use another place word (a tool extends the reach)",
        )
    anchor = (float(px), float(py), float(d.table_top_z))
    dist = math.hypot(px - bx, py - by)
    text = f"a point {100 * t:.0f}% of the way from the {s.name} to its target, on the table top"
    reasoning = (
        f"'{s.name}' is at {fmt(s.obj.position)} and its target at {fmt(tp)}; {100 * t:.0f}% of the way is "
        f"{dist:.3f} m from the robot base at ({bx:.2f}, {by:.2f})"
        + ("" if reach else f", the nearest to the base along the way (none is within {REACH_M:.2f} m)")
        + f": {fmt(anchor)}."
    )
    return GroundedRegion(text, anchor, reasoning)


def _segment_distance(px: float, py: float, a: tuple[float, float], b: tuple[float, float]) -> float:
    dx, dy = b[0] - a[0], b[1] - a[1]
    n = dx * dx + dy * dy
    t = 0.0 if n == 0 else min(1.0, max(0.0, ((px - a[0]) * dx + (py - a[1]) * dy) / n))
    return math.hypot(px - (a[0] + t * dx), py - (a[1] + t * dy))


def aside_region(s: Scene) -> GroundedRegion:
    """A free spot to push the object (one in the way of the task's object) to: out of the way and in reach.

    Spots on rings :data:`ASIDE_DISTANCES_M` around the object, :data:`ASIDE_DIRECTIONS` a ring; a spot counts when it
    is on the table, within the arm's reach (:mod:`reach`), its footprint circle (half the object's diagonal) and the
    way there keep :data:`ASIDE_CLEARANCE_M` from every other body's footprint and from the corridor the task's object
    sweeps to its target, and the pusher's start behind the object is free too. The nearest ring with such a spot
    wins; on it, the spot farthest from the corridor. ``PlannerError(invalid_request)`` when none is free.
    """
    d = s.d
    main = Scene.of(d)
    x, y, _ = s.obj.position
    lo, hi = s.horizontal_extents()
    radius = math.hypot(lo, hi) / 2
    others = [b for b in d.bodies if b.role != "table" and b.name != s.name]
    tp = main.target_point()
    mx, my, _ = main.obj.position
    corridor = ((mx, my), (tp[0], tp[1])) if tp is not None and main.name != s.name else None
    half_main = main.horizontal_extents()[1] / 2
    x0, x1, y0, y1 = d.table_bounds

    def free(px: float, py: float, pad: float) -> bool:
        return all(not in_footprint(b, px, py) and footprint_distance(b, px, py) >= pad for b in others)

    best: tuple[float, float, float, float] | None = None
    for dist in ASIDE_DISTANCES_M:
        for k in range(ASIDE_DIRECTIONS):
            ang = 2 * math.pi * k / ASIDE_DIRECTIONS
            ux, uy = math.cos(ang), math.sin(ang)
            px, py = x + dist * ux, y + dist * uy
            if not (x0 + radius <= px <= x1 - radius and y0 + radius <= py <= y1 - radius):
                continue
            if not within_reach(d, px, py):
                continue
            way = [(x + dist * ux * t, y + dist * uy * t) for t in (0.25, 0.5, 0.75, 1.0)]
            if not all(free(wx, wy, radius + ASIDE_CLEARANCE_M) for wx, wy in way):
                continue
            back = radius + ASIDE_PUSHER_M
            if not free(x - back * ux, y - back * uy, ASIDE_CLEARANCE_M):
                continue
            margin = math.inf
            if corridor is not None:
                margin = _segment_distance(px, py, *corridor) - half_main - radius
                if margin < ASIDE_CLEARANCE_M:
                    continue
            if best is None or margin > best[0] + 1e-9:
                best = (margin, px, py, dist)
        if best is not None:
            break
    if best is None:
        raise PlannerError(
            ErrorCode.invalid_request,
            f"no free spot within {ASIDE_DISTANCES_M[-1]:.2f} m of '{s.name}' at {fmt(s.obj.position)} is on the "
            f"table, in the arm's reach and out of the way of '{main.name}' and its target; use another place word",
        )
    _, px, py, dist = best
    anchor = (float(px), float(py), float(d.table_top_z))
    text = f"a free spot {dist:.2f} m from the {s.name}, out of the way of the {main.name}, on the table top"
    reasoning = (
        f"'{s.name}' at {fmt(s.obj.position)} is in the way of '{main.name}'"
        + (f" on its way to {fmt(tp)}" if tp is not None else "")
        + f"; the nearest free spot in the arm's reach clear of the other bodies and of that way is {dist:.2f} m "
        f"from it: {fmt(anchor)}."
    )
    return GroundedRegion(text, anchor, reasoning)


def waypoint_region(s: Scene) -> GroundedRegion:
    """The next waypoint of the push path from where the object lies to its target around what blocks the way.

    The path (:meth:`Scene.push_detour`: fixtures, and the movable objects the step's ``around`` names) is found
    afresh from the object's current pose, so a plan of several ``waypoint`` pushes follows it corner by corner;
    once the straight way is clear the anchor is the target's (the next push heads straight there).
    ``PlannerError(invalid_request)`` when the way is blocked and no path keeps clear.
    """
    tp = s.target_point()
    if tp is None:
        raise PlannerError(
            ErrorCode.invalid_request, "place 'waypoint' needs a target pose or region in the scene description"
        )
    detour = s.push_detour(planning=False)
    if detour is None:
        blocked = s.push_blocked()
        if blocked:
            raise PlannerError(
                ErrorCode.invalid_request,
                f"the straight push of '{s.name}' to its target meets {', '.join(blocked)} and no path of at most "
                f"{MAX_WAYPOINTS} waypoints on the table and in the arm's reach keeps clear of it; use another plan",
            )
        region = target_region(s)
        return GroundedRegion(
            region.text, region.anchor, f"The straight way to the target is clear. {region.reasoning}"
        )
    wx, wy = detour.waypoints[0]
    anchor = (float(wx), float(wy), float(s.d.table_top_z))
    text = f"the next corner of a push path around the {', '.join(detour.blockers)} to the target, on the table top"
    reasoning = (
        f"The straight push of '{s.name}' from {fmt(s.obj.position)} to {fmt(tp)} would bring it within "
        f"{100 * DETOUR_CLEARANCE_M:.0f} cm of {', '.join(detour.blockers)}; the shortest path clear of every "
        f"obstacle goes through {len(detour.waypoints)} waypoint(s) "
        + ", ".join(f"({x:.3f}, {y:.3f})" for x, y in detour.waypoints)
        + f" ({detour.length_m:.3f} m); the next is {fmt(anchor)}."
    )
    return GroundedRegion(text, anchor, reasoning)


def target_region(s: Scene) -> GroundedRegion:
    """The target: its centre's foot on the table top when it rests there, else the target point itself."""
    tp = s.target_point()
    if tp is None:
        raise PlannerError(
            ErrorCode.invalid_request, "place 'target' needs a target pose or region in the scene description"
        )
    kind = "target pose" if s.d.target_pose is not None else "target region"
    anchor = (float(tp[0]), float(tp[1]), float(s.d.table_top_z if s.target_on_surface() else tp[2]))
    text = f"the {kind} of the {s.name}" + (", on the table top" if s.target_on_surface() else "")
    return GroundedRegion(text, anchor, f"The {kind} is centred at {fmt(tp)}; the anchor is {fmt(anchor)}.")


def reason_region(s: Scene, place: str) -> GroundedRegion:
    """Region reasoning: the place word (canonical, known) as a description and a world anchor."""
    if place == "target":
        return target_region(s)
    if place == "nearest table edge":
        return table_edge_region(s)
    if place == "toward target":
        return toward_target_region(s)
    if place == "aside":
        return aside_region(s)
    if place == "waypoint":
        return waypoint_region(s)
    x, y, _ = s.obj.position
    if place == "nearest fixture":
        if not s.fixtures:
            raise PlannerError(
                ErrorCode.invalid_request,
                "place 'nearest fixture' needs a static fixture in the scene, and it has none; use another place word",
            )
        refused: list[str] = []
        for f in sorted(s.fixtures, key=lambda b: (footprint_distance(b, x, y), b.name)):
            try:
                return fixture_region(s, f, nearest=True)
            except PlannerError as exc:  # out of reach: the next nearest fixture
                refused.append(exc.message)
        raise PlannerError(
            ErrorCode.invalid_request, "no fixture has a side within the arm's reach: " + "; ".join(refused)
        )
    by_name = {b.name: b for b in s.fixtures}
    if place not in by_name:  # check_place admits only the generic words and fixture names
        raise PlannerError(ErrorCode.invalid_request, f"no fixture {place!r}; fixtures: {fixture_names(s.d)}")
    return fixture_region(s, by_name[place])


def place_refusal(s: Scene, place: str) -> str | None:
    """Why the place cannot be grounded for the scene's object (out of reach, no such fixture), or None when it can."""
    try:
        reason_region(s, place)
    except PlannerError as exc:
        return exc.message
    return None


def offline_ground(request: GroundRequest, *, backend: str = "offline") -> GroundResponse:
    """Ground the step's place word from the scene description and the camera (no image, no model).

    Region reasoning (:func:`reason_region`) gives a description and a world anchor; 2D grounding
    projects the anchor with the observation's camera (``adaptpnp.camera.project``). Any backend
    that reasons from the description (the oracle too) can answer with this function.
    ``PlannerError(invalid_request)`` when the place word is unknown (the message names the known
    ones), the step acts on no movable object, or the region is not in the camera's view.
    """
    place = check_place(request)
    d = request.observation.description
    step = request.step
    s = Scene.of(d)
    if step.object != s.name:
        by_name = {b.name: b for b in d.bodies}
        s = Scene(
            d=d,
            obj=by_name[step.object or ""],
            fixtures=s.fixtures,
            others=[b for b in d.bodies if b.role == "object" and b.name != step.object],
        )
    around = step.params.get("around")
    if isinstance(around, str) and around.strip():
        s = dataclasses.replace(s, immovable=frozenset(n.strip() for n in around.split(",") if n.strip()))
    region = reason_region(s, place)
    view, (u, v), note = choose_view(request.observation, region.anchor)
    how = "in the top view (a body hides it in the main view)" if view == "top" else "in the main view"
    how += f"; {note}" if note else ""
    return GroundResponse(
        place=str(step.params["place"]),
        region=region.text,
        pixel=(u, v),
        view=view,
        anchor=region.anchor,
        reasoning=f"{region.reasoning} It projects to pixel ({u:.1f}, {v:.1f}) {how}.",
        backend=backend,
        model="rules-v1",
    )


#: A body entered this close before the anchor (metres along the line of sight) does not hide it: the anchor lies
#: on the table a centimetre from a fixture's foot, and the fixture's box reaches down to the table top.
SIGHT_SLACK_M = 0.005
#: Where every view's line of sight to the anchor meets a body first, the view whose first hit is nearest the anchor
#: is used when that hit is at most this far from it (metres): the back-projected depth then lands on a thin body
#: over or beside the place (a chamfer plate over a wall's foot, a card's edge next to a ramp's foot), close enough
#: for the twin's sampling around the anchor; farther, the place is refused.
SIGHT_TOLERANCE_M = 0.03


def sight_blocker(eye: Sequence[float], point: Sequence[float], d: SceneDescription) -> tuple[str, float] | None:
    """The body the segment from a camera at ``eye`` to ``point`` enters first (the table aside) and how far before
    ``point`` it enters it (metres), or None when none is entered more than :data:`SIGHT_SLACK_M` before it.

    Each body is its oriented bounding box (``size_m`` at its position and orientation; yaw only when the description
    gives no orientation), so compound and mesh bodies hide a little more than they do.
    """
    length = math.dist(eye, point)
    if length <= SIGHT_SLACK_M:
        return None
    first, name = 1.0 - SIGHT_SLACK_M / length, None
    for b in d.bodies:
        if b.role == "table":
            continue
        q = b.orientation if b.orientation is not None else quat_from_yaw(math.radians(b.yaw_deg))
        t = segment_box_entry(eye, point, b.position, q, b.size_m)
        if t is not None and t < first:
            first, name = t, b.name
    return None if name is None else (name, (1.0 - first) * length)


def choose_view(observation: Observation, anchor: Sequence[float]) -> tuple[ViewName, tuple[float, float], str]:
    """The view to point at ``anchor`` in, its pixel, and a note on what is in the way (empty when nothing is).

    The main (``scene``) view when its camera sees the anchor, else the first other view that does (the top one);
    else the view whose line of sight meets a body nearest the anchor, when within :data:`SIGHT_TOLERANCE_M` of it.
    ``PlannerError(invalid_request)`` when the anchor is outside every image or hidden farther in each (the
    back-projected depth would land on that body, not on the place); the message says which.
    """
    misses: list[str] = []
    near: list[tuple[float, ViewName, tuple[float, float], str]] = []
    for name in views_of(observation):
        cam = view_of(observation, name).camera
        k = cam.intrinsics
        u, v, depth = (float(c) for c in project(anchor, camera_spec(cam))[0])
        if not (
            math.isfinite(u)
            and math.isfinite(v)
            and depth > k.near
            and 0 <= u <= k.width - 1
            and 0 <= v <= k.height - 1
        ):
            misses.append(f"{name} view: at ({u:.1f}, {v:.1f}), depth {depth:.3f} m, outside {k.width}x{k.height}")
            continue
        blocked = sight_blocker(cam.extrinsics.position, anchor, observation.description)
        if blocked is None:
            return name, (u, v), ""
        body, gap = blocked
        misses.append(f"{name} view: hidden behind {body!r}, met {100 * gap:.1f} cm before it")
        near.append((gap, name, (u, v), f"{body!r} is in the way, {100 * gap:.1f} cm before it"))
    if near and min(near)[0] <= SIGHT_TOLERANCE_M:
        _, name, pixel, note = min(near)
        return name, pixel, note
    more = "" if observation.top is not None else "; a scene's top_camera gives a second, top-down view"
    raise PlannerError(
        ErrorCode.invalid_request,
        f"the place's anchor ({fmt(anchor)}) is not in the camera's view of any image ({'; '.join(misses)}); move "
        f"the camera so it sees the region or use another place word{more}",
    )
