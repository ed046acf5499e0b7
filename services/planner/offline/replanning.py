"""Replanning rules: which strategies to try next, read off the attempt history.

After a failure the latest error code (and the primitive of the step that failed) picks an ordered list of
strategies from :data:`REPLAN_RULES`, then :data:`DEFAULT_ORDER` follows. The task planner
(:mod:`services.planner.offline.task_planner`) plans the first that applies to the scene, untried plans
before ones that failed differently; a plan that already failed with the latest error code, or failed
twice, is never proposed again (plans are compared by :func:`signature`). After :data:`REPEAT_ON` errors
the last plan is run once more first.
"""

from __future__ import annotations

from adaptpnp.contracts import AttemptRecord, ErrorCode, PlanStep, Primitive

#: Replanning rules: (error code, failed primitive or None for any) -> strategies to try, in order. The rule for the
#: failed primitive is used when there is one, else the code's rule for any primitive. The first strategy that applies
#: to the scene and is untried wins (else the first that failed only once, another way); DEFAULT_ORDER follows.
REPLAN_RULES: dict[tuple[ErrorCode | None, Primitive | None], tuple[str, ...]] = {
    # too wide / too thin to grasp where it lies: push it (pose on the table), or make it graspable first
    # (on another face than the target's, a push cannot turn it over: tip it first, then push or carry it)
    (ErrorCode.no_grasp_found, None): (
        "clear_then_pick_and_place",
        "push_to_target",
        "push_around",
        "tip_then_push",
        "tip_then_pick",
        "tip_then_place_on_pad",
        "fixture_then_grasp",
        "edge_then_grasp",
        "rotate_then_pick",
        "rotate_to_target",
    ),
    # fingers closed on nothing, or the object slid out while carried: grasp differently, or stop grasping
    (ErrorCode.not_grasped, None): ("regrasp", "push_to_target", "push_around", "edge_then_grasp"),
    (ErrorCode.slipped, None): ("push_to_target", "push_around", "regrasp", "edge_then_grasp"),
    # a push that slips is a tool push: the tool shifted in the hand; grasp it afresh and try again
    (ErrorCode.slipped, Primitive.push): ("tool_retry", "push_to_target", "push_around", "push_closer_then_pick"),
    # the arm cannot reach the object or the target: push toward the target first, or extend reach with a tool
    (ErrorCode.out_of_reach, None): ("push_to_target", "push_around", "push_closer_then_pick", "use_tool"),
    # the object itself is beyond reach (its grasp failed so): extend the reach with a tool, else try a push
    (ErrorCode.out_of_reach, Primitive.grasp): ("use_tool", "push_to_target", "push_around", "push_closer_then_pick"),
    # it was held but the target is beyond reach: a tool, else a push (a pick after a push nearer gets no closer)
    (ErrorCode.out_of_reach, Primitive.moveto): ("use_tool", "push_to_target", "push_around", "push_closer_then_pick"),
    (ErrorCode.out_of_reach, Primitive.push): ("use_tool", "push_closer_then_pick", "pick_and_place"),
    # the object stopped following the pusher: push again from another face, or carry it instead
    (ErrorCode.push_stalled, None): (
        "clear_then_push",
        "push_around",
        "push_retry",
        "fixture_retry",
        "pick_and_place",
        "edge_then_grasp",
    ),
    # no joint solution / contact with the scene: a push needs another contact; a grasp or carry another primitive
    (ErrorCode.ik_failure, Primitive.push): ("push_retry", "pick_and_place", "use_tool"),
    (ErrorCode.ik_failure, None): ("push_to_target", "push_around", "rotate_to_target", "edge_then_grasp", "use_tool"),
    (ErrorCode.collision, Primitive.push): (
        "clear_then_push",
        "push_around",
        "push_retry",
        "pick_and_place",
        "edge_then_grasp",
    ),
    (ErrorCode.collision, None): (
        "clear_then_pick_and_place",
        "push_to_target",
        "push_around",
        "edge_then_grasp",
        "rotate_then_pick",
    ),
    # knocked over or off the table: place it gently instead of shoving it
    (ErrorCode.object_fell, None): ("pick_and_place", "push_retry", "push_to_target", "push_around"),
    (ErrorCode.timeout, None): ("push_retry", "push_to_target", "push_around", "pick_and_place"),
    # the twin found no stable sub-goal for the step: change primitive
    (ErrorCode.no_feasible_subgoal, None): (
        "push_to_target",
        "push_around",
        "pick_and_place",
        "edge_then_grasp",
        "rotate_to_target",
    ),
    # every step ran but the goal was not met: refine with another push
    (None, None): ("push_retry", "push_to_target", "push_around", "pick_and_place"),
    (ErrorCode.target_not_met, None): ("push_retry", "push_to_target", "push_around", "pick_and_place"),
}

#: After these errors of the last attempt (every step ran, the result missed), that plan is run once more from the
#: current state before anything new is tried, unless a push can refine the pose (``Scene.planar_target``: the
#: target is on the table on the object's current face, or the object rests at the target's level): a plan that
#: reached its end is the best guess, and its sub-goals are sampled afresh from where the object now lies. It is
#: not repeated after failing twice, nor when it starts with a grasp of an object no grasp was found for.
REPEAT_ON: frozenset[ErrorCode] = frozenset({ErrorCode.target_not_met})

#: Fallback order after the rule's own strategies: simplest first.
DEFAULT_ORDER: tuple[str, ...] = (
    "pick_and_place",
    "push_to_target",
    "push_around",
    "fixture_then_grasp",
    "edge_then_grasp",
    "push_closer_then_pick",
    "fixture_retry",
    "tip_then_push",
    "tip_then_pick",
    "tip_then_place_on_pad",
    "rotate_to_target",
    "rotate_then_pick",
    "use_tool",
    "push_retry",
    "regrasp",
    "tool_retry",
    "clear_then_pick_and_place",
    "clear_then_push",
)


def signature(steps: list[PlanStep]) -> tuple[str, ...]:
    """What makes two plans the same plan: their steps, primitive, object and parameters alike."""
    return tuple(s.model_dump_json() for s in steps)


def failed_primitive(a: AttemptRecord) -> Primitive | None:
    """The primitive of the attempt's failed step, or None (no failed step, or one outside its plan)."""
    if a.failed_step is None or not 0 <= a.failed_step < len(a.plan.steps):
        return None
    return a.plan.steps[a.failed_step].primitive


def error_code(a: AttemptRecord) -> ErrorCode | None:
    """The attempt's error code; None when every step ran and only the goal was missed."""
    return a.error.code if a.error is not None else None
