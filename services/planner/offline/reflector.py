"""The offline reflector: the likely cause of a failed step and advice for the replan, from the scene facts.

The cause names the measurements that explain the error (the object's narrowest width against the gripper's
opening, its thickness, where it lies against the arm's reach, the nearest fixture). The advice describes the
alternatives the replanning rules (:mod:`services.planner.offline.replanning`) favour for that error; the rules
themselves decide from the error code and the scene, not from this text.
"""

from __future__ import annotations

from adaptpnp.contracts import ErrorCode, Primitive, Reflection, ReflectRequest, ReflectResponse
from services.planner.base import PlannerError
from services.planner.offline.footprints import resting_extents, resting_height
from services.planner.offline.scene_facts import THIN_M, Scene, fmt


def reflect(request: ReflectRequest, *, backend: str = "offline") -> ReflectResponse:
    """Why step ``request.failed_step`` failed with ``request.error``, and what the replan should do instead."""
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
    lo = resting_extents(obj, d.table_top_z)[0]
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
        elif resting_height(obj, d.table_top_z) < THIN_M:
            cause = (
                f"'{obj.name}' is only {resting_height(obj, d.table_top_z):.3f} m thick and lies flat on the table; "
                "the fingers cannot "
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
            f"The arm cannot reach the pose needed for {step.label()}: '{obj.name}' at {fmt(obj.position)}"
            + (f", target at {fmt(tp)}" if tp is not None else "")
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
        advice = "Move it more gently: carry it with a grasp, or push with shorter strokes away from the table edge."
    elif code is ErrorCode.no_feasible_subgoal:
        cause = f"The digital twin found no stable, reachable sub-goal pose for {step.label()}."
        advice = "Choose a primitive or place whose result can rest stably on the table."
    elif code is ErrorCode.timeout:
        cause = f"{step.label()} ran out of its time budget before reaching the sub-goal."
        advice = "Retry from the current pose, which is closer to the goal, or use a more direct primitive."
    else:
        cause = f"The step could not run ({code.value})."
        advice = "Replan with a different primitive."
    return ReflectResponse(reflection=Reflection(cause=f"{where} {cause}", advice=advice), backend=backend)
