"""The ``sample`` job (push, rotate, moveto): sub-goal candidates from the twin around an anchor.

The anchor is the target pose when ``params["place"] == "target"`` (its position and yaw, or the target
region's centre); any other place word is grounded (:mod:`.grounding`, the observation is then fetched
with depth); a step with no place samples around the object's current position (read from the episode's
state: nothing is rendered when no image is needed). The seed derives from
the task seed, attempt and step, so a rerun samples the same candidates. The rendered candidates go to
the ``select`` job; none feasible is a ``no_feasible_subgoal`` failure.
"""

from __future__ import annotations

import math
from typing import Any

from adaptpnp.contracts import (
    EpisodeState,
    ErrorCode,
    ErrorInfo,
    Job,
    JobKind,
    Observation,
    PlanStep,
    Pose,
    Primitive,
    SampleRequest,
    SceneSpec,
    Status,
    Task,
)
from adaptpnp.geometry import heading_of
from services.gateway.jobs.chain import derive_seed, new_job
from services.gateway.jobs.context import JobContext, JobOutcome, failed, pose_brief
from services.gateway.jobs.grounding import TARGET_PLACE, GroundingError, ground, needs_grounding


def held_in_hand(step: PlanStep, obs: Observation | EpisodeState) -> Pose | None:
    """The grasp transform of the object a moveto carries, as the executor's observation reports it (the twin checks
    the hand pose that places it at each candidate); None for other steps or when it is not what the hand holds."""
    held = obs.held
    if step.primitive is not Primitive.moveto or held is None or held.object != step.object:
        return None
    return held.in_hand


def target_pose_of(scene: SceneSpec, step: PlanStep) -> Pose | None:
    """The task's target pose for a ``moveto`` whose place is the target (its face decides the placement)."""
    if (
        step.primitive is Primitive.moveto
        and step.params.get("place") == TARGET_PLACE
        and scene.target.pose is not None
    ):
        return scene.target.pose
    return None


def anchor_of(
    ctx: JobContext,
    job: Job,
    task: Task,
    scene: SceneSpec,
    step: PlanStep,
    obs: Observation | EpisodeState,
    prefix: str,
) -> tuple[tuple[float, float, float], float | None, dict[str, Any] | None]:
    """The world anchor (and heading) to sample around, and a summary of the grounding when there was one.

    ``place == "target"``: the target pose (or region centre). Another place: grounded by the planner to a
    pixel, back-projected through the depth image (:func:`.grounding.ground`); :class:`GroundingError` when that
    cannot be done. No place: the object's current position.
    """
    target = scene.target
    if step.params.get("place") == TARGET_PLACE:
        if target.pose is not None:
            return tuple(target.pose.position), heading_of(target.pose.orientation), None  # type: ignore[return-value]
        assert target.region is not None
        return tuple(target.region.center), None, None  # type: ignore[return-value]
    if needs_grounding(step):
        assert isinstance(obs, Observation), "a grounded place needs the observation's images and depth"
        anchor, grounding = ground(ctx, job, task, step, obs, prefix)
        return anchor, None, grounding
    name = step.object or target.object
    pose = obs.object_poses.get(name)
    if pose is None:
        raise RuntimeError(f"the observation has no pose of {name!r}; observed: {sorted(obs.object_poses)}")
    return tuple(pose.position), None, None  # type: ignore[return-value]


def run_sample(ctx: JobContext, job: Job, task: Task, scene: SceneSpec) -> JobOutcome:
    """Sample step ``job.step_index``'s sub-goal candidates; the ``select`` job follows."""
    plan = ctx.require_plan(job)
    index = job.step_index or 0
    step = plan.steps[index]
    obs: Observation | EpisodeState = ctx.observe(task.id, depth=True) if needs_grounding(step) else ctx.state(task.id)
    prefix = f"attempt{job.attempt}-step{index}"
    try:
        anchor, anchor_yaw, grounding = anchor_of(ctx, job, task, scene, step, obs, prefix)
    except GroundingError as exc:
        return failed(exc.error, summary={"step": step.label(), "grounding": exc.summary})
    seed = derive_seed(task.seed, job.attempt, index)
    result = ctx.clients.twin.sample(
        SampleRequest(
            scene=scene,
            object_poses=obs.object_poses,
            step=step,
            next_step=plan.steps[index + 1] if index + 1 < len(plan.steps) else None,
            anchor=anchor,
            anchor_yaw=anchor_yaw,
            anchor_pose=target_pose_of(scene, step),
            held_in_hand=held_in_hand(step, obs),
            n_candidates=task.options.n_candidates,
            seed=seed,
        )
    )
    views = []
    for c in result.candidates:
        views.append(
            {
                "index": c.index,
                "score": round(c.score, 4),
                "pose": pose_brief(c.pose),
                "image": ctx.save_png(task.id, f"{prefix}-candidate{c.index}.png", c.image),
            }
        )
    summary: dict[str, Any] = {
        "step": step.label(),
        "seed": seed,
        "anchor": [round(v, 4) for v in anchor],
        "anchor_yaw_deg": None if anchor_yaw is None else round(math.degrees(anchor_yaw), 2),
        **({"grounding": grounding} if grounding is not None else {}),
        "n_sampled": result.n_sampled,
        "n_feasible": result.n_feasible,
        "rejected": result.rejected,
        "candidates": views,
    }
    if not result.candidates:
        rejected = ", ".join(f"{k}: {v}" for k, v in sorted(result.rejected.items())) or "none recorded"
        error = ErrorInfo(
            code=ErrorCode.no_feasible_subgoal,
            message=f"no feasible sub-goal for step {index} ({step.label()}): {result.n_sampled} candidates "
            f"sampled around {summary['anchor']}, all rejected ({rejected})",
        )
        return failed(error, summary=summary)
    output = {
        "candidates": [c.model_dump(mode="json") for c in result.candidates],
        "description": obs.description.model_dump(mode="json"),
    }
    return JobOutcome(
        Status.succeeded,
        summary=summary,
        output=output,
        successors=[new_job(task.id, JobKind.select, job.attempt, step_index=index, parent_id=job.id)],
        progress=[
            f"attempt {job.attempt} step {index}: {result.n_feasible} of {result.n_sampled} sampled sub-goals "
            f"feasible, {len(result.candidates)} rendered"
        ],
    )
