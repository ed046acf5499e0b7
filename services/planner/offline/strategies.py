"""Strategies: the ways of solving a task the offline planner knows, each a plan builder for a scene.

A strategy's builder returns the plan skeleton for a scene, or None when the strategy does not apply to
it (a push when no push can reach the target, a fixture push with no fixture near, a tool plan with no
tool). The plans use the place words of :data:`~services.planner.offline.grounding.PLACES` (and fixture
names); which strategy is tried when is the replanning rules' business
(:mod:`services.planner.offline.replanning`). A strategy whose place the arm cannot reach (grounding would refuse
it: :func:`~services.planner.offline.grounding.place_refusal`) does not apply.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from adaptpnp.contracts import PlanStep, Primitive
from services.planner.offline.grounding import place_refusal
from services.planner.offline.scene_facts import THIN_M, Scene


@dataclass(frozen=True)
class Strategy:
    """One way of solving the task, as a plan builder with an applicability test.

    ``summary`` is how the planner's reasoning names it; ``build`` gives the plan's steps, or None when the
    strategy does not apply to the scene; ``grasps_in_place`` marks plans that grasp the object where it lies
    (skipped once such a grasp found no grasp).
    """

    name: str
    summary: str
    build: Callable[[Scene], list[PlanStep] | None]
    grasps_in_place: bool = False


def _step(primitive: Primitive, obj: str | None = None, **params: str) -> PlanStep:
    return PlanStep(primitive=primitive, object=obj, params=dict(params))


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
    """Straight to the target; not when something blocks the straight way and a path around it exists."""
    if not s.planar_target() or s.push_detour() is not None:
        return None
    return [_step(Primitive.push, s.name, place="target")]


def _push_retry(s: Scene) -> list[PlanStep] | None:
    if not s.planar_target() or s.push_detour() is not None:
        return None
    return [_step(Primitive.push, s.name, place="target", contact="alternate")]


def _push_around(s: Scene) -> list[PlanStep] | None:
    """A fixture (or an object a push could not move) blocks the straight way: push it from waypoint to waypoint
    around it (:meth:`Scene.push_detour`), then to the target. Each ``waypoint`` step is grounded afresh from where
    the object then lies (the next corner of the path from there); ``around`` names the movable objects to avoid."""
    if not s.planar_target():
        return None
    detour = s.push_detour()
    if detour is None:
        return None
    params = {"place": "waypoint"}
    if s.immovable:
        params["around"] = ",".join(sorted(s.immovable))
    return [
        *(_step(Primitive.push, s.name, **params) for _ in detour.waypoints),
        _step(Primitive.push, s.name, place="target"),
    ]


def _edge_then_grasp(s: Scene) -> list[PlanStep] | None:
    if place_refusal(s, "nearest table edge") is not None:
        return None
    return [_step(Primitive.push, s.name, place="nearest table edge"), *_pick_and_place(s)]


def _push_closer_then_pick(s: Scene) -> list[PlanStep] | None:
    if s.target_point() is None or place_refusal(s, "toward target") is not None:
        return None
    return [_step(Primitive.push, s.name, place="toward target"), *_pick_and_place(s)]


def _rotate_to_target(s: Scene) -> list[PlanStep] | None:
    if s.d.target_pose is None or not s.target_on_surface() or s.same_face_as_target():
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
    return [_step(Primitive.rotate, s.name, place="target"), *_pick_and_place(s)]


def _tip_then_place_on_pad(s: Scene) -> list[PlanStep] | None:
    """Lying too wide to grasp, its target on a pad on a face where it fits the gripper: tip it over on the table
    (toward the target, where the arm reaches), then grasp it and carry it onto the pad."""
    if not s.needs_tip_onto_pad() or place_refusal(s, "toward target") is not None:
        return None
    return [_step(Primitive.rotate, s.name, place="toward target"), *_pick_and_place(s)]


def _clear_first(s: Scene) -> list[PlanStep] | None:
    """The step that pushes the object in the way aside (to a free spot in reach), or None when nothing is in the
    way or no such spot is free."""
    blocking = s.obstacle()
    if blocking is None:
        return None
    other = s.with_object(blocking[0].name)
    if place_refusal(other, "aside") is not None:
        return None
    return [_step(Primitive.push, blocking[0].name, place="aside")]


def _clear_then_pick_and_place(s: Scene) -> list[PlanStep] | None:
    first = _clear_first(s)
    if first is None or s.horizontal_extents()[0] >= s.d.gripper_max_aperture_m:
        return None
    return [*first, *_pick_and_place(s)]


def _clear_then_push(s: Scene) -> list[PlanStep] | None:
    first = _clear_first(s)
    if first is None or not s.planar_target():
        return None
    return [*first, _step(Primitive.push, s.name, place="target")]


def _fixture_then_grasp(s: Scene) -> list[PlanStep] | None:
    """Flat and too thin to pinch, a fixture nearby: push it against the fixture so part of it rises, then grasp it."""
    if not s.flat_and_thin() or s.target_point() is None:
        return None
    fx = s.tilt_fixture()
    if fx is None:
        return None
    return [_step(Primitive.push, s.name, place=fx[0].name), *_pick_and_place(s)]


def _fixture_retry(s: Scene) -> list[PlanStep] | None:
    """The fixture plan again from where the object is now (after its push stalled), from another contact."""
    if min(s.obj.size_m) >= THIN_M or s.target_point() is None:  # a thin card, however it lies now
        return None
    fx = s.tilt_fixture()
    if fx is None:
        return None
    return [_step(Primitive.push, s.name, place=fx[0].name, contact="alternate"), *_pick_and_place(s)]


def _rotate_then_pick(s: Scene) -> list[PlanStep] | None:
    if not s.fixtures or place_refusal(s, "nearest fixture") is not None:
        return None
    return [_step(Primitive.rotate, s.name, place="nearest fixture"), *_pick_and_place(s)]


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


#: The strategies by name (the replanning rules name them); a dict in a fixed order, the order of this table.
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
            "push_around",
            "push it around what blocks the straight way, from waypoint to waypoint clear of it, then to the target",
            _push_around,
        ),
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
            "tip_then_place_on_pad",
            "tip it about a support edge on the table onto a face where it fits the gripper, then grasp it and carry "
            "it onto the pad (or fixture) its target rests on",
            _tip_then_place_on_pad,
        ),
        Strategy(
            "rotate_then_pick", "tilt it against the nearest fixture to expose an edge, then pick", _rotate_then_pick
        ),
        Strategy(
            "use_tool", "take the elongated object as a tool and push or pull the target object with it", _use_tool
        ),
        Strategy(
            "clear_then_pick_and_place",
            "push the object in the way aside to a free spot the arm reaches, then grasp the object and carry it to "
            "the target",
            _clear_then_pick_and_place,
        ),
        Strategy(
            "clear_then_push",
            "push the object in the way aside to a free spot the arm reaches, then push the object to the target",
            _clear_then_push,
        ),
        Strategy("tool_retry", "grasp the tool afresh and push or pull the target object with it again", _tool_retry),
    )
}
