"""The offline task planner: a plan skeleton from the scene facts, the strategies and the replanning rules.

With no feedback the plan is the simplest one, a direct pick-and-place (``grasp``, ``moveto(place="target")``,
``release``); physical feasibility is left to execution. After a failure the replanning rules
(:mod:`services.planner.offline.replanning`) order the strategies; the first that applies to the scene is
planned, untried plans before ones that failed differently. A plan that already failed with the latest error
code (the same way), or failed twice, is never proposed again. Lessons from the whole history also apply: once
a plan starting with a direct grasp of the object found no grasp, plans that grasp it where it lies are skipped.
When nothing is left, ``PlannerError(planner_error)`` says so. The answer's reasoning is a chain of thought in
the paper's order: object identities, spatial relations, environment features, execution feedback, decision.

The ``seed`` of a request is not used: the rules have no randomness.
"""

from __future__ import annotations

import dataclasses
import math

from adaptpnp.contracts import (
    ErrorCode,
    PlanRequest,
    PlanResponse,
    PlanSkeleton,
    PlanStep,
    Primitive,
    check_plan,
)
from adaptpnp.geometry import wrap_angle, yaw_of
from services.planner.base import PlannerError, movable_object_names
from services.planner.offline.replanning import (
    DEFAULT_ORDER,
    REPEAT_ON,
    REPLAN_RULES,
    error_code,
    failed_primitive,
    signature,
)
from services.planner.offline.scene_facts import Scene, fmt
from services.planner.offline.strategies import STRATEGIES, Strategy


def plan(request: PlanRequest, *, backend: str = "offline") -> PlanResponse:
    """The next plan skeleton for the request's scene and attempt history (see the module docstring)."""
    history = request.history
    # another object whose push stalled (pushing it aside): too heavy or stuck; later pushes go around it
    immovable = frozenset(
        step.object
        for a in history
        if error_code(a) is ErrorCode.push_stalled
        and a.failed_step is not None
        and 0 <= a.failed_step < len(a.plan.steps)
        and (step := a.plan.steps[a.failed_step]).primitive is Primitive.push
        and step.object is not None
        and step.object != request.observation.description.target_object
    )
    scene = dataclasses.replace(Scene.of(request.observation.description), immovable=immovable)
    failures: dict[tuple[str, ...], list[ErrorCode | None]] = {}
    for a in history:
        failures.setdefault(signature(a.plan.steps), []).append(error_code(a))
    latest = error_code(history[-1]) if history else None
    ungraspable_in_place = {
        a.plan.steps[0].object
        for a in history
        if error_code(a) is ErrorCode.no_grasp_found and a.plan.steps and a.plan.steps[0].primitive is Primitive.grasp
    }

    blocking = scene.obstacle() if not history else None
    if not history and blocking is not None:
        order: tuple[str, ...] = ("clear_then_pick_and_place", "clear_then_push", "push_around", "pick_and_place")
        rule_text = (
            f"There is no execution feedback yet, but '{blocking[0].name}' lies {blocking[1]}: I move it out of the "
            "way first, then pick and place (or, too wide to grasp, push) the object."
        )
    elif not history:
        order = ("pick_and_place",)
        rule_text = "There is no execution feedback yet, so I start with the simplest plan: a direct pick-and-place."
    else:
        last = history[-1]
        code, prim = error_code(last), failed_primitive(last)
        order = REPLAN_RULES.get((code, prim)) or REPLAN_RULES.get((code, None)) or DEFAULT_ORDER
        rule_text = (
            f"The last attempt failed with {code.value if code else 'an unmet goal'}"
            f"{f' during {prim.value}' if prim else ''}; for that the alternatives are, in order: "
            + ", ".join(STRATEGIES[n].summary for n in order)
            + "."
        )

    if history and latest in REPEAT_ON and not scene.planar_target():
        last = history[-1]
        past = failures.get(signature(last.plan.steps), [])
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
            reasoning = _reasoning(request, scene, text, [], repeat, steps)
            return PlanResponse(plan=PlanSkeleton(steps=steps, reasoning=reasoning), backend=backend, model="rules-v1")

    names = list(dict.fromkeys([*order, *DEFAULT_ORDER]))
    skipped: list[str] = []
    options: list[tuple[int, int, Strategy, list[PlanStep]]] = []
    for rank, n in enumerate(names):
        strategy = STRATEGIES[n]
        steps = strategy.build(scene)
        if steps is None:
            continue
        sig = signature(steps)
        past = failures.get(sig, [])
        if latest in past or len(past) >= 2:
            skipped.append(f"{strategy.summary} (already failed this way)")
            continue
        if strategy.grasps_in_place and scene.name in ungraspable_in_place:
            skipped.append(f"{strategy.summary} (no grasp was found where it lies)")
            continue
        moved = sorted({st.object for st in steps if st.primitive is Primitive.push and st.object in immovable})
        if moved:
            skipped.append(f"{strategy.summary} (a push could not move {', '.join(moved)})")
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
    reasoning = _reasoning(request, scene, rule_text, skipped, chosen, steps)
    return PlanResponse(plan=PlanSkeleton(steps=steps, reasoning=reasoning), backend=backend, model="rules-v1")


def _reasoning(
    request: PlanRequest,
    s: Scene,
    rule_text: str,
    skipped: list[str],
    chosen: Strategy,
    steps: list[PlanStep],
) -> str:
    """The chain of thought recorded with the plan: the five parts of the paper's prompt, then the plan."""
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
        rel.append(f"'{s.name}' is at {fmt(s.obj.position)}, {dist:.3f} m from its {kind} {fmt(tp)}")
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
        f"across and {s.horizontal_height():.3f} m high",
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
            f"'{s.name}' lies flat and is only {s.horizontal_height():.3f} m thick"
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
