"""The offline planner: deterministic rules over the scene description and the attempt history.

No network, no randomness, no benchmark names: it reads only ``observation.description`` (a
:class:`SceneDescription`) and the history of earlier attempts, as a VLM would read the prompt.

Planning follows the paper's loop. With no feedback the plan is the simplest one, a direct
pick-and-place (``grasp``, ``moveto(place="target")``, ``release``); physical feasibility is left
to execution. After a failure the latest error code picks an ordered list of alternative
*strategies* from :data:`REPLAN_RULES` (then :data:`DEFAULT_ORDER`); the first that applies to the
scene is planned, untried plans before ones that failed differently. A plan that already failed
with the latest error code (the same way), or failed twice, is never proposed again. Lessons from
the whole history also apply: once a direct grasp of an object found no grasp, plans that grasp it
where it lies are skipped. When nothing is left, ``PlannerError(planner_error)`` says so.

What the rules read from the scene: whether a push can reach the target (target on the table, the object on
the same face as the target: the description's ``upright`` flag against the target orientation); when it is
on another face, its extents on the target's face against the gripper's opening decide between tipping it
then pushing it (too wide) and tipping it then carrying it (fits); an elongated movable object is a tool,
taken first when the object or the target is beyond reach (the tool skill grasps the tool itself). A pose target
resting on a fixture (a pad, a shelf: the fixture whose top is where the object's underside would be) is not on the
table: a push cannot lift the object there, unless the object already rests at the target's level. An object lying
flat and too thin to pinch (under :data:`THIN_M`) that found no grasp is pushed against a nearby fixture (within
:data:`FIXTURE_REACH_M`, not the target's support; touching fixtures form one group, named by its tallest standing
member: a wall with its chamfer, a slot's backstop with its floor; a lone ramp by itself) so that part of it rises off
the table, then grasped and carried; with no such fixture, or after that failed, it is pushed to overhang the nearest
table edge instead; a fixture push that stalled is tried once more from where the object stopped. A plan that ran
every step but missed the target is run once more from the current state (:data:`REPEAT_ON`) unless the object rests
at the target's level, where a push refines it. For a
``rotate`` step the selector takes the candidate on the target's face (which face ends down is what a tip
decides), for other target steps the nearest in position and heading.

The ``seed`` of a request is not used: the rules have no randomness.

Place words the plans use (the gateway resolves them to anchor points; see :data:`PLACES`):
``"target"`` (the target pose or region), ``"nearest table edge"`` (an overhang at the table edge
nearest the object), ``"toward target"`` (a point between the object and its target, inside the
arm's reach), ``"nearest fixture"`` (against the static fixture nearest the object).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from adaptpnp.contracts import (
    AttemptRecord,
    CandidateView,
    ErrorCode,
    ObjectDescription,
    PlanRequest,
    PlanResponse,
    PlanSkeleton,
    PlanStep,
    Primitive,
    Reflection,
    ReflectRequest,
    ReflectResponse,
    SceneDescription,
    SelectRequest,
    SelectResponse,
    check_plan,
)
from adaptpnp.contracts.grounding import GroundRequest, GroundResponse
from adaptpnp.geometry import (
    box_symmetries,
    cylinder_symmetries,
    quat_multiply,
    quat_to_matrix,
    symmetric_orientation_error,
    wrap_angle,
    yaw_of,
)
from services.planner.base import (
    PlannerError,
    check_candidates,
    check_place,
    fixture_names,
    movable_object_names,
)

#: Place words of the offline planner's plans, with what they mean (the gateway grounds them).
PLACES: dict[str, str] = {
    "target": "the target pose (or region) of the object",
    "nearest table edge": "a pose overhanging the table edge nearest the object, so a gripper can reach under it",
    "toward target": "a pose between the object and its target, inside the arm's reach",
    "nearest fixture": "against the static fixture nearest the object (tilt about the contact edge)",
}

#: Selection score: position error (m) + YAW_WEIGHT_M_PER_RAD * symmetry-blind yaw error (rad).
#: One success tolerance of each counts the same: 3 cm of position error weighs as much as 10 degrees of yaw.
YAW_WEIGHT_M_PER_RAD = 0.03 / math.radians(10.0)

#: A pose target (or an object) is at a surface's level when its centre is this close to resting height on it, m.
REST_HEIGHT_TOL_M = 0.01
#: An object lying flat and thinner than this cannot be pinched off the table (fingertips need height to close on).
THIN_M = 0.02
#: Fixtures farther than this from a flat object (footprint distance) are not used to tilt it, metres.
FIXTURE_REACH_M = 0.30
#: Fixtures whose footprints are this close are one group (a wall and its chamfer), metres.
FIXTURE_JOIN_M = 0.01

#: An object counts as a tool when its longest horizontal side is this many times its shortest ...
TOOL_ASPECT = 2.5
#: ... and at least this long, metres.
TOOL_MIN_LENGTH_M = 0.15


def _step(primitive: Primitive, obj: str | None = None, **params: str) -> PlanStep:
    return PlanStep(primitive=primitive, object=obj, params=dict(params))


@dataclass(frozen=True)
class Scene:
    """What the rules need from a scene description, computed once."""

    d: SceneDescription
    obj: ObjectDescription
    fixtures: list[ObjectDescription]
    others: list[ObjectDescription]

    @classmethod
    def of(cls, d: SceneDescription) -> Scene:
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

    def target_upright(self) -> bool:
        if self.d.target_pose is None:
            return True
        return float(quat_to_matrix(self.d.target_pose.orientation)[2, 2]) > math.cos(math.radians(10))

    def target_rest_half_height(self) -> float | None:
        """Half the object's height once it rests as the target pose has it (its extent along the up axis), m."""
        if self.d.target_pose is None:
            return None
        m = quat_to_matrix(self.d.target_pose.orientation)
        up = int(np.argmax(np.abs(m[2, :])))
        return float(self.obj.size_m[up]) / 2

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
            if not f.upright or not _in_footprint(f, tx, ty):
                continue
            top = f.position[2] + f.size_m[2] / 2
            if abs(tz - half - top) <= REST_HEIGHT_TOL_M:
                return f, top - self.d.table_top_z
        return None

    def at_target_level(self) -> bool:
        """Whether the object already rests at the target's height on the same face (e.g. on the target's pad).

        The description's ``upright`` flag says only whether the body's z axis points up: a box turned over (z axis
        down, as a carry may set it down) rests on the same pair of faces. So when the flags differ the height
        decides: at the target's height, the object rests on a face of the target's extent, and when no other
        extent of the object is that tall within the tolerance, on the target's pair of faces.
        """
        if self.d.target_pose is None:
            return False
        half = self.target_rest_half_height()
        if half is None or abs(self.obj.position[2] - self.d.target_pose.position[2]) > REST_HEIGHT_TOL_M:
            return False
        if self.obj.upright == self.target_upright():
            return True
        return sum(1 for extent in self.obj.size_m if abs(extent / 2 - half) <= REST_HEIGHT_TOL_M) == 1

    def flat_and_thin(self) -> bool:
        """Lying flat and thinner than :data:`THIN_M`: fingers can neither get under it nor around its thickness."""
        return self.obj.upright and self.obj.size_m[2] < THIN_M

    def tilt_fixture(self) -> tuple[ObjectDescription, list[ObjectDescription], float] | None:
        """The fixture to push a flat, thin object against so part of it rises (a wall, a ramp, a slot), if any.

        Candidates: fixtures within :data:`FIXTURE_REACH_M` of the object's centre (footprint distance),
        except the one the target rests on (where the object goes, not what tilts it). Fixtures whose
        footprints touch (within :data:`FIXTURE_JOIN_M`) form one group (a wall and its chamfer, a slot's
        floor and backstop); the nearest group is taken and named by its tallest upright member (the body
        the others are attached to), else its nearest member. Returns (named fixture, group, distance).
        """
        support = self.target_support()
        x, y, _ = self.obj.position
        near = [
            f
            for f in self.fixtures
            if (support is None or f.name != support[0].name) and _footprint_distance(f, x, y) <= FIXTURE_REACH_M
        ]
        if not near:
            return None
        groups: list[list[ObjectDescription]] = []
        for f in sorted(near, key=lambda b: b.name):
            joined = [g for g in groups if any(_footprints_touch(f, h) for h in g)]
            merged = [f, *(h for g in joined for h in g)]
            groups = [g for g in groups if g not in joined] + [merged]

        def gdist(g: list[ObjectDescription]) -> float:
            return min(_footprint_distance(b, x, y) for b in g)

        group = min(groups, key=lambda g: (gdist(g), min(b.name for b in g)))
        upright = [b for b in group if b.upright]
        if upright:
            named = max(upright, key=lambda b: (b.position[2] + b.size_m[2] / 2, b.name))
        else:
            named = min(group, key=lambda b: (_footprint_distance(b, x, y), b.name))
        return named, sorted(group, key=lambda b: b.name), gdist(group)

    def planar_target(self) -> bool:
        """Whether a push (SE(2): x, y, yaw on its support) can in principle reach the target: the target rests on
        the table on the object's current face, or the object already rests at the target's level (on its pad)."""
        return (self.target_on_surface() and self.obj.upright == self.target_upright()) or self.at_target_level()

    def needs_tip(self) -> bool:
        """Whether the object rests on another face than the target pose's (upright now but not there, or the reverse).

        Only a pose target on the table counts: the description's ``upright`` flag and the target's orientation
        are all the planner sees of the faces.
        """
        return self.d.target_pose is not None and self.target_on_surface() and self.obj.upright != self.target_upright()

    def extents_at_target(self) -> tuple[float, float] | None:
        """The object's horizontal extents (smaller, larger) once it rests as the target pose has it, metres."""
        if self.d.target_pose is None:
            return None
        m = quat_to_matrix(self.d.target_pose.orientation)
        up = int(np.argmax(np.abs(m[2, :])))  # the body axis that points (most nearly) up at the target
        lo, hi = sorted(float(v) for i, v in enumerate(self.obj.size_m) if i != up)
        return lo, hi

    def fits_gripper_at_target(self) -> bool:
        """Whether, resting as at the target, the object is narrower than the gripper's opening (graspable)."""
        ext = self.extents_at_target()
        return ext is not None and ext[0] < self.d.gripper_max_aperture_m

    def horizontal_extents(self) -> tuple[float, float]:
        sx, sy, _ = self.obj.size_m
        return (min(sx, sy), max(sx, sy)) if self.obj.upright else tuple(sorted(self.obj.size_m)[:2])  # type: ignore[return-value]

    def tool(self) -> ObjectDescription | None:
        """An elongated movable object that could serve as a hook or pusher, if any (longest first)."""
        tools = []
        for b in self.others:
            lo, hi = sorted(b.size_m[:2])
            if hi >= TOOL_MIN_LENGTH_M and hi >= TOOL_ASPECT * lo:
                tools.append(b)
        return max(tools, key=lambda b: (max(b.size_m[:2]), b.name)) if tools else None

    def nearest_edge(self) -> tuple[str, float]:
        x, y, _ = self.obj.position
        x0, x1, y0, y1 = self.d.table_bounds
        edges = {"-x": x - x0, "+x": x1 - x, "-y": y - y0, "+y": y1 - y}
        side = min(edges, key=lambda k: (edges[k], k))
        return side, edges[side]

    def nearest_fixture(self) -> tuple[ObjectDescription, float] | None:
        if not self.fixtures:
            return None
        x, y, _ = self.obj.position

        def dist(b: ObjectDescription) -> float:
            return math.hypot(b.position[0] - x, b.position[1] - y)

        f = min(self.fixtures, key=lambda b: (dist(b), b.name))
        return f, dist(f)


@dataclass(frozen=True)
class Strategy:
    """One way of solving the task, as a plan builder with an applicability test."""

    name: str
    summary: str
    build: Callable[[Scene], list[PlanStep] | None]
    grasps_in_place: bool = False


def _pick_and_place(s: Scene) -> list[PlanStep]:
    return [
        _step(Primitive.grasp, s.name),
        _step(Primitive.moveto, s.name, place="target"),
        _step(Primitive.release),
    ]


def _regrasp(s: Scene) -> list[PlanStep]:
    return [
        _step(Primitive.grasp, s.name, approach="alternate"),
        _step(Primitive.moveto, s.name, place="target"),
        _step(Primitive.release),
    ]


def _push_to_target(s: Scene) -> list[PlanStep] | None:
    return [_step(Primitive.push, s.name, place="target")] if s.planar_target() else None


def _push_retry(s: Scene) -> list[PlanStep] | None:
    return [_step(Primitive.push, s.name, place="target", contact="alternate")] if s.planar_target() else None


def _edge_then_grasp(s: Scene) -> list[PlanStep]:
    return [
        _step(Primitive.push, s.name, place="nearest table edge"),
        _step(Primitive.grasp, s.name),
        _step(Primitive.moveto, s.name, place="target"),
        _step(Primitive.release),
    ]


def _push_closer_then_pick(s: Scene) -> list[PlanStep] | None:
    if s.target_point() is None:
        return None
    return [
        _step(Primitive.push, s.name, place="toward target"),
        _step(Primitive.grasp, s.name),
        _step(Primitive.moveto, s.name, place="target"),
        _step(Primitive.release),
    ]


def _rotate_to_target(s: Scene) -> list[PlanStep] | None:
    if s.d.target_pose is None or not s.target_on_surface() or s.obj.upright == s.target_upright():
        return None
    return [_step(Primitive.rotate, s.name, place="target")]


def _tip_then_push(s: Scene) -> list[PlanStep] | None:
    """On another face than the target's and too wide for the gripper on the target's face: tip it, then push it."""
    if not s.needs_tip() or s.fits_gripper_at_target():
        return None
    return [_step(Primitive.rotate, s.name, place="target"), _step(Primitive.push, s.name, place="target")]


def _tip_then_pick(s: Scene) -> list[PlanStep] | None:
    """On another face than the target's and narrow enough to grasp on the target's face: tip it, then carry it."""
    if not s.needs_tip() or not s.fits_gripper_at_target():
        return None
    return [
        _step(Primitive.rotate, s.name, place="target"),
        _step(Primitive.grasp, s.name),
        _step(Primitive.moveto, s.name, place="target"),
        _step(Primitive.release),
    ]


def _fixture_then_grasp(s: Scene) -> list[PlanStep] | None:
    """Flat and too thin to pinch, a fixture nearby: push it against the fixture so part of it rises, then grasp it."""
    if not s.flat_and_thin() or s.target_point() is None:
        return None
    fx = s.tilt_fixture()
    if fx is None:
        return None
    return [
        _step(Primitive.push, s.name, place=fx[0].name),
        _step(Primitive.grasp, s.name),
        _step(Primitive.moveto, s.name, place="target"),
        _step(Primitive.release),
    ]


def _fixture_retry(s: Scene) -> list[PlanStep] | None:
    """The fixture plan again from where the object is now (after its push stalled), from another contact."""
    if s.obj.size_m[2] >= THIN_M or s.target_point() is None:
        return None
    fx = s.tilt_fixture()
    if fx is None:
        return None
    return [
        _step(Primitive.push, s.name, place=fx[0].name, contact="alternate"),
        _step(Primitive.grasp, s.name),
        _step(Primitive.moveto, s.name, place="target"),
        _step(Primitive.release),
    ]


def _rotate_then_pick(s: Scene) -> list[PlanStep] | None:
    if not s.fixtures:
        return None
    return [
        _step(Primitive.rotate, s.name, place="nearest fixture"),
        _step(Primitive.grasp, s.name),
        _step(Primitive.moveto, s.name, place="target"),
        _step(Primitive.release),
    ]


def _use_tool(s: Scene) -> list[PlanStep] | None:
    tool = s.tool()
    if tool is None or s.target_point() is None:
        return None
    # no separate grasp of the tool: the tool skill grasps it itself (a tool held in the air would fall in the twin,
    # which has no arm, and every sub-goal would be rejected as disturbing it)
    return [
        _step(Primitive.push, s.name, place="target", tool=tool.name),
        _step(Primitive.release),
    ]


def _tool_retry(s: Scene) -> list[PlanStep] | None:
    """The tool plan again with a fresh grasp of the tool (after the tool slipped in the hand)."""
    tool = s.tool()
    if tool is None or s.target_point() is None:
        return None
    return [
        _step(Primitive.push, s.name, place="target", tool=tool.name, approach="alternate"),
        _step(Primitive.release),
    ]


STRATEGIES: dict[str, Strategy] = {
    s.name: s
    for s in (
        Strategy(
            "pick_and_place", "grasp the object and carry it to the target", _pick_and_place, grasps_in_place=True
        ),
        Strategy("regrasp", "grasp again from another approach, then carry it", _regrasp, grasps_in_place=True),
        Strategy("push_to_target", "push it over the table to the target (non-prehensile, SE(2))", _push_to_target),
        Strategy("push_retry", "push it to the target again, from another contact face", _push_retry),
        Strategy(
            "fixture_then_grasp",
            "push it against the nearby fixture (a wall, ramp or slot: whatever stands there) so that part of it "
            "rises off the table, then grasp the raised part and carry it to the target",
            _fixture_then_grasp,
        ),
        Strategy(
            "fixture_retry",
            "push it against the nearby fixture again, from where it is now and another contact, then grasp the "
            "raised part and carry it to the target",
            _fixture_retry,
        ),
        Strategy(
            "edge_then_grasp", "push it to overhang the nearest table edge, then grasp the overhang", _edge_then_grasp
        ),
        Strategy("push_closer_then_pick", "push it toward the target into reach, then pick it", _push_closer_then_pick),
        Strategy("rotate_to_target", "rotate it about a support edge into the target orientation", _rotate_to_target),
        Strategy(
            "tip_then_push",
            "tip it about a support edge onto the face the target rests on, then push it to the target (it is too "
            "wide for the gripper on that face too)",
            _tip_then_push,
        ),
        Strategy(
            "tip_then_pick",
            "tip it about a support edge onto the face the target rests on, where it fits the gripper, then grasp it "
            "and carry it to the target",
            _tip_then_pick,
        ),
        Strategy(
            "rotate_then_pick", "tilt it against the nearest fixture to expose an edge, then pick", _rotate_then_pick
        ),
        Strategy(
            "use_tool", "take the elongated object as a tool and push or pull the target object with it", _use_tool
        ),
        Strategy("tool_retry", "grasp the tool afresh and push or pull the target object with it again", _tool_retry),
    )
}

#: Replanning rules: (error code, failed primitive or None for any) -> strategies to try, in order.
#: The first that applies to the scene and has not failed the same way wins; DEFAULT_ORDER follows.
REPLAN_RULES: dict[tuple[ErrorCode | None, Primitive | None], tuple[str, ...]] = {
    # too wide / too thin to grasp where it lies: push it (pose on the table), or make it graspable first
    # (on another face than the target's, a push cannot turn it over: tip it first, then push or carry it)
    (ErrorCode.no_grasp_found, None): (
        "push_to_target",
        "tip_then_push",
        "tip_then_pick",
        "fixture_then_grasp",
        "edge_then_grasp",
        "rotate_then_pick",
        "rotate_to_target",
    ),
    # fingers closed on nothing, or the object slid out while carried: grasp differently, or stop grasping
    (ErrorCode.not_grasped, None): ("regrasp", "push_to_target", "edge_then_grasp"),
    (ErrorCode.slipped, None): ("push_to_target", "regrasp", "edge_then_grasp"),
    # a push that slips is a tool push: the tool shifted in the hand; grasp it afresh and try again
    (ErrorCode.slipped, Primitive.push): ("tool_retry", "push_to_target", "push_closer_then_pick"),
    # the arm cannot reach the object or the target: push toward the target first, or extend reach with a tool
    (ErrorCode.out_of_reach, None): ("push_to_target", "push_closer_then_pick", "use_tool"),
    # the object itself is beyond reach (its grasp failed so): extend the reach with a tool, else try a push
    (ErrorCode.out_of_reach, Primitive.grasp): ("use_tool", "push_to_target", "push_closer_then_pick"),
    # it was held but the target is beyond reach: a tool, else a push (a pick after a push nearer gets no closer)
    (ErrorCode.out_of_reach, Primitive.moveto): ("use_tool", "push_to_target", "push_closer_then_pick"),
    (ErrorCode.out_of_reach, Primitive.push): ("use_tool", "push_closer_then_pick", "pick_and_place"),
    # the object stopped following the pusher: push again from another face, or carry it instead
    (ErrorCode.push_stalled, None): ("push_retry", "fixture_retry", "pick_and_place", "edge_then_grasp"),
    # no joint solution / contact with the scene: a push needs another contact; a grasp or carry another primitive
    (ErrorCode.ik_failure, Primitive.push): ("push_retry", "pick_and_place", "use_tool"),
    (ErrorCode.ik_failure, None): ("push_to_target", "rotate_to_target", "edge_then_grasp", "use_tool"),
    (ErrorCode.collision, Primitive.push): ("push_retry", "pick_and_place", "edge_then_grasp"),
    (ErrorCode.collision, None): ("push_to_target", "edge_then_grasp", "rotate_then_pick"),
    # knocked over or off the table: place it gently instead of shoving it
    (ErrorCode.object_fell, None): ("pick_and_place", "push_retry", "push_to_target"),
    (ErrorCode.timeout, None): ("push_retry", "push_to_target", "pick_and_place"),
    # the twin found no stable sub-goal for the step: change primitive
    (ErrorCode.no_feasible_subgoal, None): ("push_to_target", "pick_and_place", "edge_then_grasp", "rotate_to_target"),
    # every step ran but the goal was not met: refine with another push
    (None, None): ("push_retry", "push_to_target", "pick_and_place"),
    (ErrorCode.target_not_met, None): ("push_retry", "push_to_target", "pick_and_place"),
}

#: After these errors of the last attempt (every step ran, the result missed), that plan is run once more from the
#: current state before anything new is tried, unless a push can refine the pose (the object rests at the target's
#: level): a plan that reached its end is the best guess, and its sub-goals are sampled afresh from where the object
#: now lies.
REPEAT_ON: frozenset[ErrorCode] = frozenset({ErrorCode.target_not_met})

#: Fallback order after the rule's own strategies: simplest first.
DEFAULT_ORDER: tuple[str, ...] = (
    "pick_and_place",
    "push_to_target",
    "fixture_then_grasp",
    "edge_then_grasp",
    "push_closer_then_pick",
    "fixture_retry",
    "tip_then_push",
    "tip_then_pick",
    "rotate_to_target",
    "rotate_then_pick",
    "use_tool",
    "push_retry",
    "regrasp",
    "tool_retry",
)


def _signature(steps: list[PlanStep]) -> tuple[str, ...]:
    return tuple(s.model_dump_json() for s in steps)


def _failed_primitive(a: AttemptRecord) -> Primitive | None:
    if a.failed_step is None or not 0 <= a.failed_step < len(a.plan.steps):
        return None
    return a.plan.steps[a.failed_step].primitive


def _code(a: AttemptRecord) -> ErrorCode | None:
    return a.error.code if a.error is not None else None


def _fmt(p: tuple[float, ...] | list[float]) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in p) + ")"


def _yaw_sym_deg(obj: ObjectDescription) -> float:
    """Yaw period of the object's footprint: 360 / (its rotational symmetry order about z), degrees."""
    if obj.shape == "cylinder":
        return 0.0
    sx, sy, _ = obj.size_m
    return 90.0 if abs(sx - sy) < 1e-4 else 180.0


def _yaw_error(yaw: float, target: float, period_deg: float) -> float:
    """Symmetry-blind heading error (radians): headings a multiple of ``period_deg`` apart count as equal."""
    if period_deg <= 0.0:
        return 0.0
    order = 360.0 / period_deg
    return abs(wrap_angle((yaw - target) * order)) / order


def _symmetries(obj: ObjectDescription | None) -> list[tuple[float, float, float, float]]:
    """Body-frame rotations that leave the described shape unchanged (a box's half turns, a cylinder's spin)."""
    if obj is None:
        return [(0.0, 0.0, 0.0, 1.0)]
    if obj.shape == "cylinder":
        return cylinder_symmetries()
    return box_symmetries(obj.size_m)


def face_error(obj: ObjectDescription | None, q: tuple[float, ...], q_goal: tuple[float, ...]) -> float:
    """Angle (radians) between the body-frame up directions of two orientations, minimised over the symmetries.

    0 when both rest on the same face (or a symmetric one), whatever their headings: which face ends down is
    what a rotation about a support edge decides.
    """
    goal_up = quat_to_matrix(q_goal)[2, :]
    best = math.pi
    for g in _symmetries(obj):
        up = quat_to_matrix(quat_multiply(q, g))[2, :]
        best = min(best, math.acos(float(np.clip(up @ goal_up, -1.0, 1.0))))
    return best


#: A rotate candidate whose up face is within this angle of the target's rests on the target's face.
SAME_FACE_RAD = math.radians(10.0)


class OfflineBackend:
    """Deterministic planner, reflector and selector (see the module docstring for the rules)."""

    name = "offline"

    # ------------------------------------------------------------------ planning

    def plan(self, request: PlanRequest) -> PlanResponse:
        scene = Scene.of(request.observation.description)
        history = request.history
        failures: dict[tuple[str, ...], list[ErrorCode | None]] = {}
        for a in history:
            failures.setdefault(_signature(a.plan.steps), []).append(_code(a))
        latest = _code(history[-1]) if history else None
        ungraspable_in_place = {
            a.plan.steps[0].object
            for a in history
            if _code(a) is ErrorCode.no_grasp_found and a.plan.steps and a.plan.steps[0].primitive is Primitive.grasp
        }

        if not history:
            order: tuple[str, ...] = ("pick_and_place",)
            rule_text = (
                "There is no execution feedback yet, so I start with the simplest plan: a direct pick-and-place."
            )
        else:
            last = history[-1]
            code, prim = _code(last), _failed_primitive(last)
            order = REPLAN_RULES.get((code, prim)) or REPLAN_RULES.get((code, None)) or DEFAULT_ORDER
            rule_text = (
                f"The last attempt failed with {code.value if code else 'an unmet goal'}"
                f"{f' during {prim.value}' if prim else ''}; for that the alternatives are, in order: "
                + ", ".join(STRATEGIES[n].summary for n in order)
                + "."
            )

        if history and latest in REPEAT_ON and not scene.planar_target():
            last = history[-1]
            past = failures.get(_signature(last.plan.steps), [])
            grasps_first = bool(last.plan.steps) and last.plan.steps[0].primitive is Primitive.grasp
            if len(past) < 2 and not (grasps_first and scene.name in ungraspable_in_place):
                steps = list(last.plan.steps)
                plan = PlanSkeleton(steps=steps, reasoning="")
                check_plan(plan, movable_object_names(scene.d))
                repeat = Strategy(
                    "repeat",
                    "run the last plan once more from where the object lies now: every step of it ran and only the "
                    "final pose missed, so it is the best guess, and its sub-goals are sampled afresh",
                    lambda _s: steps,
                )
                text = (
                    f"The last attempt ran every step but missed the target ({latest.value}), and a push cannot "
                    "refine the pose from here (the object does not rest at the target's level)."
                )
                reasoning = self._reasoning(request, scene, text, [], repeat, steps)
                return PlanResponse(
                    plan=PlanSkeleton(steps=steps, reasoning=reasoning), backend=self.name, model="rules-v1"
                )

        names = list(dict.fromkeys([*order, *DEFAULT_ORDER]))
        skipped: list[str] = []
        options: list[tuple[int, int, Strategy, list[PlanStep]]] = []
        for rank, n in enumerate(names):
            strategy = STRATEGIES[n]
            steps = strategy.build(scene)
            if steps is None:
                continue
            sig = _signature(steps)
            past = failures.get(sig, [])
            if latest in past or len(past) >= 2:
                skipped.append(f"{strategy.summary} (already failed this way)")
                continue
            if strategy.grasps_in_place and scene.name in ungraspable_in_place:
                skipped.append(f"{strategy.summary} (no grasp was found where it lies)")
                continue
            options.append((len(past), rank, strategy, steps))
        if not options:
            raise PlannerError(
                ErrorCode.planner_error,
                f"the offline planner has no untried plan left for {scene.name!r} after {len(history)} attempts "
                f"({'; '.join(skipped)}); change the scene or use the openai backend",
            )
        _, _, chosen, steps = min(options, key=lambda o: (o[0], o[1]))
        plan = PlanSkeleton(steps=steps, reasoning="")
        check_plan(plan, movable_object_names(scene.d))
        reasoning = self._reasoning(request, scene, rule_text, skipped, chosen, steps)
        return PlanResponse(plan=PlanSkeleton(steps=steps, reasoning=reasoning), backend=self.name, model="rules-v1")

    def _reasoning(
        self,
        request: PlanRequest,
        s: Scene,
        rule_text: str,
        skipped: list[str],
        chosen: Strategy,
        steps: list[PlanStep],
    ) -> str:
        d = s.d
        lines = [f"Instruction: {request.instruction}"]
        # 1. object identities
        ids = [
            f"'{b.name}' ({b.role}, {b.shape} {b.size_m[0]:.3f} x {b.size_m[1]:.3f} x {b.size_m[2]:.3f} m"
            f"{'' if b.upright else ', tilted'})"
            for b in d.bodies
            if b.role != "table"
        ]
        lines.append(f"1. Object identities: {'; '.join(ids)}. The object to manipulate is '{s.name}'.")
        # 2. spatial relations
        rel = []
        tp = s.target_point()
        x, y, _ = s.obj.position
        if tp is not None:
            dist = math.dist(s.obj.position, tp)
            kind = "target pose" if d.target_pose is not None else "target region centre"
            rel.append(f"'{s.name}' is at {_fmt(s.obj.position)}, {dist:.3f} m from its {kind} {_fmt(tp)}")
            if d.target_pose is not None:
                dyaw = math.degrees(wrap_angle(math.radians(s.obj.yaw_deg) - yaw_of(d.target_pose.orientation)))
                rel.append(f"its heading differs from the target's by {abs(dyaw):.0f} deg")
        side, gap = s.nearest_edge()
        rel.append(f"the nearest table edge ({side}) is {gap:.3f} m from its centre")
        nf = s.nearest_fixture()
        if nf is not None:
            rel.append(f"the nearest fixture '{nf[0].name}' is {nf[1]:.3f} m away")
        for b in s.others:
            rel.append(f"'{b.name}' lies {math.hypot(b.position[0] - x, b.position[1] - y):.3f} m from it")
        lines.append(f"2. Spatial relations: {'; '.join(rel)}.")
        # 3. environment features
        lo, hi = s.horizontal_extents()
        env = [
            f"the table top is at z={d.table_top_z:.3f} m spanning x {d.table_bounds[0]:.2f}..{d.table_bounds[1]:.2f}, "
            f"y {d.table_bounds[2]:.2f}..{d.table_bounds[3]:.2f} m",
            f"the gripper opens to {d.gripper_max_aperture_m:.3f} m; '{s.name}' measures {lo:.3f} x {hi:.3f} m "
            f"across and {s.obj.size_m[2]:.3f} m high",
        ]
        if tp is not None:
            support = s.target_support()
            if s.target_on_surface():
                env.append("the target rests on the table surface")
            elif support is not None:
                env.append(
                    f"the target rests on the fixture '{support[0].name}', {support[1]:.3f} m above the table "
                    "(a push along the table cannot lift the object onto it)"
                )
            else:
                env.append("the target is off the table surface")
        if s.flat_and_thin():
            fx = s.tilt_fixture()
            env.append(
                f"'{s.name}' lies flat and is only {s.obj.size_m[2]:.3f} m thick"
                + (
                    f"; the fixture '{fx[0].name}' ({', '.join(b.name for b in fx[1])}) stands {fx[2]:.3f} m from it, "
                    "something to push it against so part of it rises"
                    if fx is not None
                    else "; no fixture stands near it (the target's own support aside)"
                )
            )
        tool = s.tool()
        if tool is not None:
            env.append(f"'{tool.name}' is long and thin and could serve as a tool")
        lines.append(f"3. Environment features: {'; '.join(env)}.")
        # 4. feedback
        if request.history:
            fb = []
            for a in request.history:
                plan_text = " -> ".join(st.label() for st in a.plan.steps)
                where = f" at step {a.failed_step}" if a.failed_step is not None else ""
                err = f"{a.error.code.value}: {a.error.message}" if a.error else "the goal was not met"
                item = f"attempt {a.attempt} [{plan_text}] failed{where} ({err})"
                if a.reflection is not None:
                    item += f"; reflection: {a.reflection.cause} Advice: {a.reflection.advice}"
                fb.append(item)
            lines.append(f"4. Execution feedback: {' | '.join(fb)}")
        else:
            lines.append("4. Execution feedback: none yet.")
        # 5. decision
        lines.append(f"5. Decision: {rule_text}")
        if skipped:
            lines.append(f"   Skipped: {'; '.join(skipped)}.")
        lines.append(f"   I choose to {chosen.summary}.")
        lines.append("Plan: " + " -> ".join(st.label() for st in steps))
        return "\n".join(lines)

    # ---------------------------------------------------------------- reflection

    def reflect(self, request: ReflectRequest) -> ReflectResponse:
        d = request.observation.description
        scene = Scene.of(d)
        if request.failed_step >= len(request.plan.steps):
            raise PlannerError(
                ErrorCode.invalid_request,
                f"failed_step {request.failed_step} is past the plan's last step ({len(request.plan.steps) - 1})",
            )
        step = request.plan.steps[request.failed_step]
        by_name = {b.name: b for b in d.bodies}
        obj = by_name.get(step.object or "", scene.obj)
        lo = min(obj.size_m[:2]) if obj.upright else sorted(obj.size_m)[0]
        aperture = d.gripper_max_aperture_m
        planar = scene.planar_target()
        code = request.error.code
        where = f"Step {request.failed_step} ({step.label()}) failed with {code.value}: {request.error.message}."

        if code is ErrorCode.no_grasp_found:
            if lo > aperture:
                cause = (
                    f"'{obj.name}' is {lo:.3f} m across at its narrowest horizontal side, wider than the gripper's "
                    f"{aperture:.3f} m opening, so no parallel-jaw grasp fits around it."
                )
            elif obj.size_m[2] < 0.02:
                cause = (
                    f"'{obj.name}' is only {obj.size_m[2]:.3f} m thick and lies flat on the table; the fingers cannot "
                    "get under or around it."
                )
            else:
                cause = (
                    f"'{obj.name}' ({lo:.3f} m across) would fit the {aperture:.3f} m opening, so the approach must be "
                    "blocked: fixtures or neighbours leave no collision-free grasp."
                )
            if planar:
                advice = (
                    "Do not grasp it where it lies. Push it to the target pose on the table "
                    "with a single non-prehensile push."
                )
            elif scene.needs_tip() and obj.name == scene.name:
                ext = scene.extents_at_target()
                fits = scene.fits_gripper_at_target()
                advice = (
                    f"It rests on another face than the target pose's, and a push cannot turn it over: tip it about "
                    f"a support edge onto the target's face first. On that face it is {ext[0]:.3f} m across"  # type: ignore[index]
                    + (
                        f", narrower than the {aperture:.3f} m opening: then grasp it and carry it to the target."
                        if fits
                        else f", still wider than the {aperture:.3f} m opening: then push it to the target."
                    )
                )
            else:
                support = scene.target_support() if obj.name == scene.name else None
                raised = (
                    f"The target rests on '{support[0].name}', {support[1]:.3f} m above the table: a push along the "
                    "table cannot lift it there, so it must be carried. "
                    if support is not None
                    else ""
                )
                fx = scene.tilt_fixture() if obj.name == scene.name and scene.flat_and_thin() else None
                if fx is not None:
                    named, group, dist = fx
                    others = ", ".join(repr(b.name) for b in group if b is not named)
                    parts = f" (with {others})" if others else ""
                    advice = (
                        f"{raised}Make it graspable first: push it against the fixture '{named.name}'{parts}, "
                        f"{dist:.3f} m away, so that its leading edge rides up the fixture's face or tips over it "
                        "and part of it rises off the table; then grasp the raised part, carry it to the target and "
                        "release it. If that fails, push it to overhang the nearest table edge instead."
                    )
                else:
                    advice = (
                        f"{raised}Make it graspable first: push it to overhang the nearest table edge "
                        "(or tilt it against a fixture), then grasp the exposed part."
                    )
        elif code is ErrorCode.out_of_reach:
            tp = scene.target_point()
            cause = (
                f"The arm cannot reach the pose needed for {step.label()}: '{obj.name}' at {_fmt(obj.position)}"
                + (f", target at {_fmt(tp)}" if tp is not None else "")
                + " lies outside its workspace."
            )
            tool = scene.tool()
            held_or_reached = step.primitive in (Primitive.grasp, Primitive.moveto)
            if tool is not None and held_or_reached:
                advice = (
                    f"The {'object' if step.primitive is Primitive.grasp else 'target'} is beyond the arm's reach, so "
                    f"a hand push will not get there either: use '{tool.name}' as a tool to extend the reach."
                )
            else:
                advice = "Push the object toward the target first, into the arm's reach" + (
                    f", or grasp '{tool.name}' and use it as a tool." if tool is not None else "."
                )
        elif code is ErrorCode.ik_failure:
            cause = (
                f"No joint configuration realises the end-effector pose of {step.label()}: the wrist orientation it "
                "needs is outside the arm's joint limits at that position."
            )
            advice = (
                "Use a primitive with a different approach: push from another contact face, or, if the pose needs a "
                "flip, rotate the object about a support edge."
            )
        elif code is ErrorCode.collision:
            near = scene.nearest_fixture()
            cause = f"The arm or the object hit the scene during {step.label()}" + (
                f"; the fixture '{near[0].name}' is {near[1]:.3f} m from the object." if near else "."
            )
            advice = "Approach from the free side or switch primitive so the motion clears the fixtures and neighbours."
        elif code is ErrorCode.push_stalled:
            cause = (
                f"'{obj.name}' stopped following the pusher: friction or a blocking contact held it, or the contact "
                "point slid off the face."
            )
            advice = "Push again from the current pose using another contact face, or carry the object instead."
        elif code is ErrorCode.slipped and step.params.get("tool"):
            cause = f"The tool '{step.params['tool']}' shifted in the hand while it pushed or pulled '{obj.name}'."
            advice = "Grasp the tool afresh, firmly, and use it again from where the object is now."
        elif code in (ErrorCode.slipped, ErrorCode.not_grasped):
            cause = (
                f"The grasp on '{obj.name}' did not hold ({lo:.3f} m across, gripper opening {aperture:.3f} m): the "
                "fingers closed on too little of it or it slid out while carried."
            )
            advice = (
                "Push it to the target instead of carrying it."
                if planar
                else "Grasp again closer to its centre of mass from another approach."
            )
        elif code is ErrorCode.object_fell:
            cause = f"'{obj.name}' toppled or left the table during {step.label()}."
            advice = (
                "Move it more gently: carry it with a grasp, or push with shorter strokes away from the table edge."
            )
        elif code is ErrorCode.no_feasible_subgoal:
            cause = f"The digital twin found no stable, reachable sub-goal pose for {step.label()}."
            advice = "Choose a primitive or place whose result can rest stably on the table."
        elif code is ErrorCode.timeout:
            cause = f"{step.label()} ran out of its time budget before reaching the sub-goal."
            advice = "Retry from the current pose, which is closer to the goal, or use a more direct primitive."
        else:
            cause = f"The step could not run ({code.value})."
            advice = "Replan with a different primitive."
        return ReflectResponse(reflection=Reflection(cause=f"{where} {cause}", advice=advice), backend=self.name)

    # ----------------------------------------------------------------- grounding

    def ground(self, request: GroundRequest) -> GroundResponse:
        """Region reasoning over the scene description, then the region's anchor projected into the image."""
        return offline_ground(request, backend=self.name)

    # ----------------------------------------------------------------- selection

    def select(self, request: SelectRequest) -> SelectResponse:
        check_candidates(request.candidates)
        d = request.description
        step = request.step
        about_target = step.params.get("place") == "target" and step.object in (None, d.target_object)
        best_ranked = min(request.candidates, key=lambda c: c.index)
        if about_target and d.target_pose is not None and step.primitive is Primitive.rotate:
            return self._select_face(request)
        if about_target and d.target_pose is not None:
            obj = next((b for b in d.bodies if b.name == d.target_object), None)
            period = _yaw_sym_deg(obj) if obj is not None else 180.0
            target_yaw = yaw_of(d.target_pose.orientation)

            def score(c):  # type: ignore[no-untyped-def]
                pos = math.dist(c.pose.position, d.target_pose.position)  # type: ignore[union-attr]
                yaw = _yaw_error(yaw_of(c.pose.orientation), target_yaw, period)
                return pos + YAW_WEIGHT_M_PER_RAD * yaw, pos, yaw

            scored = sorted(((score(c), c.index, c) for c in request.candidates), key=lambda t: (t[0][0], t[1]))
            (total, pos, yaw), _, best = scored[0]
            reasoning = (
                f"Step {step.label()} should bring '{d.target_object}' to its target pose; candidate {best.index} is "
                f"nearest it: {pos * 100:.1f} cm and {math.degrees(yaw):.1f} deg away (score {total:.4f} = position "
                f"error + {YAW_WEIGHT_M_PER_RAD:.3f} m/rad x yaw error, yaw modulo {period:.0f} deg)."
            )
            return SelectResponse(index=best.index, reasoning=reasoning, backend=self.name)
        if about_target and d.target_region_center is not None:
            c0 = d.target_region_center
            best = min(request.candidates, key=lambda c: (math.dist(c.pose.position, c0), c.index))
            dist = math.dist(best.pose.position, c0)
            reasoning = (
                f"Step {step.label()} should bring '{d.target_object}' into its target region; candidate {best.index} "
                f"is nearest the region centre ({dist * 100:.1f} cm)."
            )
            return SelectResponse(index=best.index, reasoning=reasoning, backend=self.name)
        return SelectResponse(
            index=best_ranked.index,
            reasoning=f"Step {step.label()} has no target to compare against; I take the twin's best-ranked candidate "
            f"{best_ranked.index}.",
            backend=self.name,
        )

    def _select_face(self, request: SelectRequest) -> SelectResponse:
        """A rotate step toward the target: the candidate on the target's face first, then the nearest in pose.

        A rotation about a support edge decides which face ends down; where it lands is for the next step. So
        candidates on the target's resting face (:func:`face_error` under :data:`SAME_FACE_RAD`) come first, and
        among them the nearest by position error + :data:`YAW_WEIGHT_M_PER_RAD` x symmetry-aware geodesic error.
        """
        d = request.description
        step = request.step
        target = d.target_pose
        assert target is not None
        obj = next((b for b in d.bodies if b.name == d.target_object), None)
        syms = _symmetries(obj)

        def key(c: CandidateView) -> tuple[bool, float, int]:
            face = face_error(obj, c.pose.orientation, target.orientation)
            pos = math.dist(c.pose.position, target.position)
            rot = symmetric_orientation_error(c.pose.orientation, target.orientation, syms)
            return face > SAME_FACE_RAD, pos + YAW_WEIGHT_M_PER_RAD * rot, c.index

        best = min(request.candidates, key=key)
        wrong_face, total, _ = key(best)
        n_same = sum(1 for c in request.candidates if not key(c)[0])
        face_deg = math.degrees(face_error(obj, best.pose.orientation, target.orientation))
        reasoning = (
            f"Step {step.label()} tips '{d.target_object}' onto another face: what matters is which face ends down. "
            f"{n_same} of {len(request.candidates)} candidates rest on the target pose's face"
            + (
                f"; of those, candidate {best.index} is nearest the target pose (score {total:.4f} = position error + "
                f"{YAW_WEIGHT_M_PER_RAD:.3f} m/rad x orientation error)."
                if not wrong_face
                else f"; none does, so I take candidate {best.index}, whose up face is nearest the target's "
                f"({face_deg:.0f} deg off)."
            )
        )
        return SelectResponse(index=best.index, reasoning=reasoning, backend=self.name)


# ---------------------------------------------------------------------- grounding
#
# Region reasoning from the scene description (no image, no depth): each place word becomes a
# positional description and a 3D anchor point; 2D grounding projects the anchor into the image
# with the observation's camera. The gateway back-projects the pixel through the depth image, so
# what counts is the pixel: every anchor is chosen on a surface the camera sees (the table top),
# a little away from a boundary, so the pixel's depth is that surface and not the background.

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

_ROBOT_BASE_RE = re.compile(r"robot base stands at \(\s*(-?\d+(?:\.\d+)?),\s*(-?\d+(?:\.\d+)?)\s*\)")


def robot_base_xy(d: SceneDescription) -> tuple[float, float]:
    """The robot base's (x, y) as the description's text states it ('the robot base stands at (x, y)'), else (0, 0)."""
    m = _ROBOT_BASE_RE.search(d.text)
    return (float(m.group(1)), float(m.group(2))) if m else (0.0, 0.0)


@dataclass(frozen=True)
class GroundedRegion:
    """A grounded region: what it is in words, and the world point that stands for it."""

    text: str
    anchor: tuple[float, float, float]
    reasoning: str


def table_edge_region(s: Scene) -> GroundedRegion:
    """The table edge nearest the object's centre, skipping the edge the arm stands at.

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
    side = min(sides, key=lambda k: (gaps[k], k))
    inset = EDGE_INSET_M
    cx = min(max(x, x0 + inset), x1 - inset)
    cy = min(max(y, y0 + inset), y1 - inset)
    point = {
        "-x": (x0 + inset, cy),
        "+x": (x1 - inset, cy),
        "-y": (cx, y0 + inset),
        "+y": (cx, y1 - inset),
    }[side]
    anchor = (float(point[0]), float(point[1]), float(d.table_top_z))
    skipped = sorted(set(gaps) - set(sides))
    text = (
        f"the nearest table edge to the {s.name} (the {side} edge, {gaps[side]:.3f} m from its centre), "
        "on the table top"
    )
    reasoning = (
        f"'{s.name}' is at {_fmt(s.obj.position)}; its distances to the table edges are "
        + ", ".join(f"{k}: {v:.3f} m" for k, v in gaps.items())
        + (f" (the {', '.join(skipped)} edge is where the arm stands, skipped)" if skipped else "")
        + f". The nearest is {side}; the anchor is the edge point straight across from its centre, "
        f"{100 * inset:.1f} cm inside the edge: {_fmt(anchor)}."
    )
    return GroundedRegion(text, anchor, reasoning)


def _footprint_point(f: ObjectDescription, x: float, y: float) -> tuple[float, float, float, str]:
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


def _footprint_distance(f: ObjectDescription, x: float, y: float) -> float:
    wx, wy, _, _ = _footprint_point(f, x, y)
    return math.hypot(wx - x, wy - y)


def _in_footprint(f: ObjectDescription, x: float, y: float) -> bool:
    """Whether (x, y) lies inside the fixture's footprint rectangle (its x and y extents about its heading)."""
    yaw = math.radians(f.yaw_deg)
    dx, dy = x - f.position[0], y - f.position[1]
    lx, ly = math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy
    return abs(lx) <= f.size_m[0] / 2 and abs(ly) <= f.size_m[1] / 2


def _footprint_outline(f: ObjectDescription, per_side: int = 8) -> list[tuple[float, float]]:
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


def _footprints_touch(a: ObjectDescription, b: ObjectDescription) -> bool:
    """Whether two fixtures' footprints overlap or come within :data:`FIXTURE_JOIN_M` (sampled outlines)."""
    for p, q in ((a, b), (b, a)):
        for x, y in _footprint_outline(p):
            if _in_footprint(q, x, y) or _footprint_distance(q, x, y) <= FIXTURE_JOIN_M:
                return True
    return False


def fixture_region(s: Scene, fixture: ObjectDescription, *, nearest: bool = False) -> GroundedRegion:
    """The foot of a fixture on the side facing the object.

    The anchor is the point of the fixture's footprint boundary nearest the object's centre, moved
    :data:`FIXTURE_CLEARANCE_M` outward (toward the object) and put at table height: a point on the
    table top in front of that face, which a top-down camera sees.
    """
    x, y, _ = s.obj.position
    wx, wy, normal, face = _footprint_point(fixture, x, y)
    ax = wx + FIXTURE_CLEARANCE_M * math.cos(normal)
    ay = wy + FIXTURE_CLEARANCE_M * math.sin(normal)
    anchor = (float(ax), float(ay), float(s.d.table_top_z))
    dist = math.hypot(wx - x, wy - y)
    which = "the nearest fixture, " if nearest else ""
    text = f"the foot of {which}the {fixture.name}, on its {face} face toward the {s.name}, on the table top"
    reasoning = (
        f"'{fixture.name}' ({fixture.shape} {fixture.size_m[0]:.3f} x {fixture.size_m[1]:.3f} x "
        f"{fixture.size_m[2]:.3f} m at {_fmt(fixture.position)}, heading {fixture.yaw_deg:.0f} deg) is {dist:.3f} m "
        f"from '{s.name}' at its {face} face; the anchor is the nearest point of its footprint, "
        f"{100 * FIXTURE_CLEARANCE_M:.0f} cm out toward the object at table height: {_fmt(anchor)}."
    )
    return GroundedRegion(text, anchor, reasoning)


def toward_target_region(s: Scene) -> GroundedRegion:
    """A point part-way from the object to its target: at least half way, further if that brings it into reach.

    The fraction is the smallest in [:data:`TOWARD_MIN_FRACTION`, 1] that puts the point within :data:`REACH_M`
    of the robot base (the one nearest the base if none does); the point is kept on the table, at least half the
    object's smaller extent inside the boundary.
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

    reach = [t for t in fractions if math.hypot(at(t)[0] - bx, at(t)[1] - by) <= REACH_M]
    t = reach[0] if reach else min(fractions, key=lambda f: math.hypot(at(f)[0] - bx, at(f)[1] - by))
    px, py = at(t)
    x0, x1, y0, y1 = d.table_bounds
    margin = min(min(s.horizontal_extents()) / 2, (x1 - x0) / 2, (y1 - y0) / 2)
    px, py = min(max(px, x0 + margin), x1 - margin), min(max(py, y0 + margin), y1 - margin)
    anchor = (float(px), float(py), float(d.table_top_z))
    dist = math.hypot(px - bx, py - by)
    text = f"a point {100 * t:.0f}% of the way from the {s.name} to its target, on the table top"
    reasoning = (
        f"'{s.name}' is at {_fmt(s.obj.position)} and its target at {_fmt(tp)}; {100 * t:.0f}% of the way is "
        f"{dist:.3f} m from the robot base at ({bx:.2f}, {by:.2f})"
        + ("" if reach else f", the nearest to the base along the way (none is within {REACH_M:.2f} m)")
        + f": {_fmt(anchor)}."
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
    return GroundedRegion(text, anchor, f"The {kind} is centred at {_fmt(tp)}; the anchor is {_fmt(anchor)}.")


def reason_region(s: Scene, place: str) -> GroundedRegion:
    """Region reasoning: the place word (canonical, known) as a description and a world anchor."""
    if place == "target":
        return target_region(s)
    if place == "nearest table edge":
        return table_edge_region(s)
    if place == "toward target":
        return toward_target_region(s)
    x, y, _ = s.obj.position
    if place == "nearest fixture":
        if not s.fixtures:
            raise PlannerError(
                ErrorCode.invalid_request,
                "place 'nearest fixture' needs a static fixture in the scene, and it has none; use another place word",
            )
        f = min(s.fixtures, key=lambda b: (_footprint_distance(b, x, y), b.name))
        return fixture_region(s, f, nearest=True)
    by_name = {b.name: b for b in s.fixtures}
    if place not in by_name:  # check_place admits only the generic words and fixture names
        raise PlannerError(ErrorCode.invalid_request, f"no fixture {place!r}; fixtures: {fixture_names(s.d)}")
    return fixture_region(s, by_name[place])


def offline_ground(request: GroundRequest, *, backend: str = "offline") -> GroundResponse:
    """Ground the step's place word from the scene description and the camera (no image, no model).

    Region reasoning (:func:`reason_region`) gives a description and a world anchor; 2D grounding
    projects the anchor with the observation's camera (``adaptpnp.camera.project``). Any backend
    that reasons from the description (the oracle too) can answer with this function.
    ``PlannerError(invalid_request)`` when the place word is unknown (the message names the known
    ones), the step acts on no movable object, or the region is not in the camera's view.
    """
    from adaptpnp.camera import project
    from adaptpnp.contracts.scene import CameraSpec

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
    region = reason_region(s, place)
    cam = request.observation.camera
    k = cam.intrinsics
    u, v, depth = (float(c) for c in project(region.anchor, CameraSpec(intrinsics=k, extrinsics=cam.extrinsics))[0])
    if not (
        math.isfinite(u) and math.isfinite(v) and depth > k.near and 0 <= u <= k.width - 1 and 0 <= v <= k.height - 1
    ):
        raise PlannerError(
            ErrorCode.invalid_request,
            f"{region.text} ({_fmt(region.anchor)}) is not in the camera's view: it projects to "
            f"({u:.1f}, {v:.1f}) at depth {depth:.3f} m, outside the {k.width}x{k.height} image; "
            "move the camera so it sees the region or use another place word",
        )
    return GroundResponse(
        place=str(step.params["place"]),
        region=region.text,
        pixel=(u, v),
        anchor=region.anchor,
        reasoning=f"{region.reasoning} It projects to pixel ({u:.1f}, {v:.1f}).",
        backend=backend,
        model="rules-v1",
    )
