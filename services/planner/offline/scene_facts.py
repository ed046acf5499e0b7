"""Scene facts: what the offline planner's rules read off a scene description, computed once per request.

The rules see only ``observation.description`` (a :class:`SceneDescription`), as a VLM would read the
prompt, never a benchmark's name. From it :class:`Scene` answers the questions the strategies ask:
whether a push can reach the target (the target on the table, the object on the same face as the target:
the body axis up now against the target orientation's, whatever the axes are called, or the object resting at the
target's level); when it rests on another face, whether its extents on the target's face fit the gripper's
opening; whether the target rests on a fixture (a pad, a shelf: a push cannot lift the object there);
whether the object lies flat and too thin to pinch, and which nearby fixture it could be pushed against so
part of it rises; and which elongated movable object could serve as a tool.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from adaptpnp.contracts import ErrorCode, ObjectDescription, SceneDescription
from adaptpnp.geometry import quat_to_matrix, yaw_of
from services.planner.base import PlannerError, movable_object_names
from services.planner.offline.detour import PLAN_REACH_MARGIN_M, Detour, blocked_by, find_detour
from services.planner.offline.footprints import (
    footprint_distance,
    footprint_gap,
    footprints_touch,
    in_footprint,
    resting_extents,
    resting_height,
    up_axis,
)
from services.planner.offline.reach import fixture_foot

#: A pose target (or an object) is at a surface's level when its centre is this close to resting height on it, m.
REST_HEIGHT_TOL_M = 0.01
#: An object lying flat and thinner than this cannot be pinched off the table (fingertips need height to close on).
THIN_M = 0.02
#: Fixtures farther than this from a flat object (footprint distance) are not used to tilt it, metres.
FIXTURE_REACH_M = 0.30

#: Another object is in the way when its footprint comes this close to the corridor the object sweeps toward its
#: target (the object's half larger extent either side of the line between the centres), metres ...
CORRIDOR_CLEARANCE_M = 0.02
#: ... or this close to the object itself, where the fingers go down beside it (a finger is 2 cm thick), metres.
GRASP_CLEARANCE_M = 0.03

#: An object counts as a tool when its longest horizontal side is this many times its shortest ...
TOOL_ASPECT = 2.5
#: ... and at least this long, metres.
TOOL_MIN_LENGTH_M = 0.15


def fmt(p: tuple[float, ...] | list[float]) -> str:
    """A point as the rules write it in their reasoning: ``(x, y, z)`` to the millimetre."""
    return "(" + ", ".join(f"{v:.3f}" for v in p) + ")"


@dataclass(frozen=True)
class Scene:
    """What the rules need from a scene description, computed once.

    ``d`` is the description, ``obj`` the object to manipulate (its target object), ``fixtures`` the static
    fixtures, ``others`` the other movable objects (tool candidates) and ``immovable`` those of them a push
    failed to move.
    """

    d: SceneDescription
    obj: ObjectDescription
    fixtures: list[ObjectDescription]
    others: list[ObjectDescription]
    #: Other movable objects a push could not move (learnt from the history): pushes go around them too.
    immovable: frozenset[str] = frozenset()

    @classmethod
    def of(cls, d: SceneDescription) -> Scene:
        """The facts of a description; ``PlannerError(invalid_request)`` when its target object is not movable."""
        by_name = {b.name: b for b in d.bodies}
        if d.target_object not in by_name or by_name[d.target_object].role != "object":
            raise PlannerError(
                ErrorCode.invalid_request,
                f"the scene description's target object {d.target_object!r} is not among its movable objects "
                f"({', '.join(movable_object_names(d)) or 'none'}); describe the scene with the target object in it",
            )
        return cls(
            d=d,
            obj=by_name[d.target_object],
            fixtures=[b for b in d.bodies if b.role == "fixture"],
            others=[b for b in d.bodies if b.role == "object" and b.name != d.target_object],
        )

    def with_object(self, name: str) -> Scene:
        """The same scene's facts about another of its movable objects (the target and the rest stay the same)."""
        by_name = {b.name: b for b in self.d.bodies}
        return Scene(
            d=self.d,
            obj=by_name[name],
            fixtures=self.fixtures,
            others=[b for b in self.d.bodies if b.role == "object" and b.name != name],
            immovable=self.immovable,
        )

    @property
    def name(self) -> str:
        return self.obj.name

    def target_point(self) -> tuple[float, float, float] | None:
        if self.d.target_pose is not None:
            return tuple(self.d.target_pose.position)  # type: ignore[return-value]
        return self.d.target_region_center

    def _on_table_xy(self, x: float, y: float) -> bool:
        x0, x1, y0, y1 = self.d.table_bounds
        return x0 <= x <= x1 and y0 <= y <= y1

    def target_up_axis(self) -> int | None:
        """The body axis nearest world up at the target pose (None without a pose target)."""
        if self.d.target_pose is None:
            return None
        return int(np.argmax(np.abs(quat_to_matrix(self.d.target_pose.orientation)[2, :])))

    def same_face_as_target(self) -> bool:
        """Whether the object rests on the target pose's pair of faces (the same body axis up; a box turned over
        rests on the same pair), whatever its axes are called; a region target takes any face."""
        up = self.target_up_axis()
        return up is None or up_axis(self.obj, self.d.table_top_z) == up

    def target_rest_half_height(self) -> float | None:
        """Half the object's height once it rests as the target pose has it (its extent along the up axis), m."""
        up = self.target_up_axis()
        return None if up is None else float(self.obj.size_m[up]) / 2

    def target_on_surface(self) -> bool:
        """Whether the target rests on the table top (a pose at resting height, or a region at table level).

        A pose target resting on a fixture (a pad or a shelf on the table: :meth:`target_support`) does not.
        """
        p = self.target_point()
        if p is None or not self._on_table_xy(p[0], p[1]):
            return False
        height = p[2] - self.d.table_top_z
        slack = 0.05 if self.d.target_pose is None else 0.02
        return -0.01 <= height <= max(self.obj.size_m) / 2 + slack and self.target_support() is None

    def target_support(self) -> tuple[ObjectDescription, float] | None:
        """The fixture the target pose rests on (a pad, a shelf) and its top's height above the table, if any.

        A fixture counts when it stands upright, its footprint holds the target's centre and its top is where
        the object's underside would be at the target (within :data:`REST_HEIGHT_TOL_M`).
        """
        half = self.target_rest_half_height()
        if half is None or self.d.target_pose is None:
            return None
        tx, ty, tz = self.d.target_pose.position
        for f in self.fixtures:
            if not f.upright or not in_footprint(f, tx, ty):
                continue
            top = f.position[2] + f.size_m[2] / 2
            if abs(tz - half - top) <= REST_HEIGHT_TOL_M:
                return f, top - self.d.table_top_z
        return None

    def at_target_level(self) -> bool:
        """Whether the object already rests at the target's height on the same face (e.g. on the target's pad).

        On the target's pair of faces (:meth:`same_face_as_target`: a box turned over, as a carry may set it down,
        rests on the same pair) it does; otherwise the height decides: at the target's height, the object rests on a
        face of the target's extent, and when no other extent of the object is that tall within the tolerance, on
        the target's pair of faces.
        """
        if self.d.target_pose is None:
            return False
        half = self.target_rest_half_height()
        if half is None or abs(self.obj.position[2] - self.d.target_pose.position[2]) > REST_HEIGHT_TOL_M:
            return False
        if self.same_face_as_target():
            return True
        return sum(1 for extent in self.obj.size_m if abs(extent / 2 - half) <= REST_HEIGHT_TOL_M) == 1

    def flat_and_thin(self) -> bool:
        """Lying flat and thinner than :data:`THIN_M`: fingers can neither get under it nor around its thickness."""
        return resting_height(self.obj, self.d.table_top_z) < THIN_M

    def tilt_fixture(self) -> tuple[ObjectDescription, list[ObjectDescription], float] | None:
        """The fixture to push a flat, thin object against so part of it rises (a wall, a ramp, a slot), if any.

        Candidates: fixtures within :data:`FIXTURE_REACH_M` of the object's centre (footprint distance),
        except the one the target rests on (where the object goes, not what tilts it) and those with no side toward
        the object that the arm reaches (:func:`~services.planner.offline.reach.fixture_foot`; 1 cm out, as grounding
        puts the anchor). Fixtures whose
        footprints touch (within :data:`~services.planner.offline.footprints.FIXTURE_JOIN_M`) form one group
        (a wall and its chamfer, a slot's floor and backstop); the nearest group is taken and named by its
        tallest upright member (the body the others are attached to), else its nearest member. Returns
        (named fixture, group, distance).
        """
        support = self.target_support()
        x, y, _ = self.obj.position
        near = [
            f
            for f in self.fixtures
            if (support is None or f.name != support[0].name)
            and footprint_distance(f, x, y) <= FIXTURE_REACH_M
            and fixture_foot(self.d, f, x, y, clearance=0.01)[1]
        ]
        if not near:
            return None
        groups: list[list[ObjectDescription]] = []
        for f in sorted(near, key=lambda b: b.name):
            joined = [g for g in groups if any(footprints_touch(f, h) for h in g)]
            merged = [f, *(h for g in joined for h in g)]
            groups = [g for g in groups if g not in joined] + [merged]

        def gdist(g: list[ObjectDescription]) -> float:
            return min(footprint_distance(b, x, y) for b in g)

        group = min(groups, key=lambda g: (gdist(g), min(b.name for b in g)))
        upright = [b for b in group if b.upright]
        if upright:
            named = max(upright, key=lambda b: (b.position[2] + b.size_m[2] / 2, b.name))
        else:
            named = min(group, key=lambda b: (footprint_distance(b, x, y), b.name))
        return named, sorted(group, key=lambda b: b.name), gdist(group)

    def planar_target(self) -> bool:
        """Whether a push (SE(2): x, y, yaw on its support) can in principle reach the target: the target rests on
        the table on the object's current face, or the object already rests at the target's level (on its pad)."""
        return (self.target_on_surface() and self.same_face_as_target()) or self.at_target_level()

    def needs_tip(self) -> bool:
        """Whether the object rests on another face than the target pose's (upright now but not there, or the reverse).

        Only a pose target on the table counts: the description's ``upright`` flag and the target's orientation
        are all the planner sees of the faces.
        """
        return self.d.target_pose is not None and self.target_on_surface() and not self.same_face_as_target()

    def needs_tip_onto_pad(self) -> bool:
        """Whether the object must be tipped before it can be carried to a target on a pad (a fixture): the target
        rests on a fixture on another face than the object's now, the object lies too wide to grasp, is not thin
        (a card is raised against a fixture or an edge instead), and fits the gripper on the target's face."""
        if self.target_support() is None or self.at_target_level() or self.same_face_as_target():
            return False
        rest = resting_height(self.obj, self.d.table_top_z)
        too_wide = self.horizontal_extents()[0] >= self.d.gripper_max_aperture_m
        return too_wide and rest >= THIN_M and self.fits_gripper_at_target()

    def extents_at_target(self) -> tuple[float, float] | None:
        """The object's horizontal extents (smaller, larger) once it rests as the target pose has it, metres."""
        up = self.target_up_axis()  # the body axis that points (most nearly) up at the target
        if up is None:
            return None
        lo, hi = sorted(float(v) for i, v in enumerate(self.obj.size_m) if i != up)
        return lo, hi

    def fits_gripper_at_target(self) -> bool:
        """Whether, resting as at the target, the object is narrower than the gripper's opening (graspable)."""
        ext = self.extents_at_target()
        return ext is not None and ext[0] < self.d.gripper_max_aperture_m

    def horizontal_extents(self) -> tuple[float, float]:
        """The object's horizontal extents as it rests (smaller, larger), metres."""
        return resting_extents(self.obj, self.d.table_top_z)

    def tool(self) -> ObjectDescription | None:
        """An elongated movable object that could serve as a hook or pusher, if any (longest first)."""
        tools = []
        for b in self.others:
            lo, hi = resting_extents(b, self.d.table_top_z)
            if hi >= TOOL_MIN_LENGTH_M and hi >= TOOL_ASPECT * lo:
                tools.append(b)
        return max(tools, key=lambda b: (resting_extents(b, self.d.table_top_z)[1], b.name)) if tools else None

    def nearest_edge(self) -> tuple[str, float]:
        x, y, _ = self.obj.position
        x0, x1, y0, y1 = self.d.table_bounds
        edges = {"-x": x - x0, "+x": x1 - x, "-y": y - y0, "+y": y1 - y}
        side = min(edges, key=lambda k: (edges[k], k))
        return side, edges[side]

    def obstacle(self) -> tuple[ObjectDescription, str] | None:
        """Another movable object in the way (the nearest to the object), and where: one whose footprint comes within
        :data:`CORRIDOR_CLEARANCE_M` of the corridor the object sweeps from its centre to its target's, or within
        :data:`GRASP_CLEARANCE_M` of the object's own footprint. None when the way is clear or there is no target."""
        tp = self.target_point()
        if tp is None:
            return None
        x, y, _ = self.obj.position
        half = self.horizontal_extents()[1] / 2
        steps = max(2, int(math.hypot(tp[0] - x, tp[1] - y) / 0.01))
        line = [(x + (tp[0] - x) * i / steps, y + (tp[1] - y) * i / steps) for i in range(steps + 1)]
        found: list[tuple[float, str, ObjectDescription, str]] = []
        for b in self.others:
            gap = footprint_gap(self.obj, b)
            if gap <= GRASP_CLEARANCE_M:
                found.append((gap, b.name, b, f"{gap:.3f} m from '{self.name}', where the fingers go down beside it"))
                continue
            near = min(0.0 if in_footprint(b, px, py) else footprint_distance(b, px, py) for px, py in line)
            if near <= half + CORRIDOR_CLEARANCE_M:
                found.append(
                    (gap, b.name, b, f"across the way from '{self.name}' to its target ({near:.3f} m from the line)")
                )
        if not found:
            return None
        _, _, b, why = min(found, key=lambda f: (f[0], f[1]))
        return b, why

    def nearest_fixture(self) -> tuple[ObjectDescription, float] | None:
        if not self.fixtures:
            return None
        x, y, _ = self.obj.position

        def dist(b: ObjectDescription) -> float:
            return math.hypot(b.position[0] - x, b.position[1] - y)

        f = min(self.fixtures, key=lambda b: (dist(b), b.name))
        return f, dist(f)

    def resting_on(self) -> ObjectDescription | None:
        """The upright fixture the object rests on (its footprint holds the object's centre, its top at the object's
        underside within :data:`REST_HEIGHT_TOL_M`: a pad), if any."""
        x, y, z = self.obj.position
        bottom = z - self.horizontal_height() / 2
        for f in self.fixtures:
            top = f.position[2] + f.size_m[2] / 2
            if f.upright and in_footprint(f, x, y) and abs(top - bottom) <= REST_HEIGHT_TOL_M:
                return f
        return None

    def horizontal_height(self) -> float:
        """The object's extent along world z as it rests (along the body axis nearest up)."""
        return resting_height(self.obj, self.d.table_top_z)

    def push_obstacles(self, immovable: frozenset[str] | None = None) -> list[ObjectDescription]:
        """What a push of the object must keep clear of: every fixture but the one the target rests on and the one the
        object rests on (a pad is pushed across, not around), and the other movable objects in ``immovable`` (default
        :attr:`immovable`: those a push could not move aside)."""
        immovable = self.immovable if immovable is None else immovable
        support = self.target_support()
        skip = {support[0].name} if support is not None else set()
        here = self.resting_on()
        if here is not None:
            skip.add(here.name)
        out = [f for f in self.fixtures if f.name not in skip]
        return out + [b for b in self.others if b.name in immovable]

    def push_detour(self, immovable: frozenset[str] | None = None, *, planning: bool = True) -> Detour | None:
        """The push path around what blocks the object's straight push to its target
        (:func:`~services.planner.offline.detour.find_detour` against :meth:`push_obstacles`), or None when the
        straight way is clear, there is no target point, or no path of few enough waypoints keeps clear. A plan's path
        (``planning``) keeps :data:`~services.planner.offline.detour.PLAN_REACH_MARGIN_M` inside the reach model, the
        grounding of its next waypoint (not ``planning``) none."""
        tp = self.target_point()
        if tp is None:
            return None
        target_yaw = yaw_of(self.d.target_pose.orientation) if self.d.target_pose is not None else None
        margin = PLAN_REACH_MARGIN_M if planning else 0.0
        obstacles = self.push_obstacles(immovable)
        return find_detour(self.d, self.obj, (tp[0], tp[1]), obstacles, target_yaw=target_yaw, reach_margin=margin)

    def push_blocked(self) -> tuple[str, ...]:
        """The bodies of :meth:`push_obstacles` the object's straight push to its target would meet (swept footprint
        within :data:`~services.planner.offline.detour.CLEARANCE_M`); empty when the way is clear or no target."""
        tp = self.target_point()
        if tp is None:
            return ()
        target_yaw = yaw_of(self.d.target_pose.orientation) if self.d.target_pose is not None else None
        return blocked_by(self.d, self.obj, (tp[0], tp[1]), self.push_obstacles(), target_yaw=target_yaw)
