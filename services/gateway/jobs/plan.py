"""The ``plan`` job: observe the scene and ask the planner for a plan skeleton.

On attempt 0 it first creates the executor episode (id = task id). The planner gets the earlier
attempts (their reflections) as history. A plan with a step that needs an object and names none, or
names one not in the scene, is an ``invalid_plan`` failure, which the reflector hears.
"""

from __future__ import annotations

from typing import Any

from adaptpnp.contracts import (
    EpisodeCreate,
    ErrorCode,
    ErrorInfo,
    InvalidPlanError,
    Job,
    PlanRequest,
    SceneSpec,
    Status,
    Task,
    check_plan,
)
from services.gateway.jobs.chain import derive_seed, step_job
from services.gateway.jobs.context import JobContext, JobOutcome, failed, short


def run_plan(ctx: JobContext, job: Job, task: Task, scene: SceneSpec) -> JobOutcome:
    """Plan attempt ``job.attempt``; the first step's job follows."""
    executor = ctx.clients.executor
    if job.attempt == 0:
        executor.create_episode(EpisodeCreate(episode_id=task.id, scene=scene, seed=task.seed))
    obs = ctx.observe(task.id)
    image = ctx.save_png(task.id, f"attempt{job.attempt}-plan-observation.png", obs.rgb)
    top_image = None if obs.top is None else ctx.save_png(task.id, f"attempt{job.attempt}-plan-top.png", obs.top.rgb)
    history = ctx.history(task.id, job.attempt)
    response = ctx.ask(
        job,
        "plan",
        ctx.clients.planner.plan,
        PlanRequest(
            instruction=task.instruction,
            observation=obs,
            history=history,
            seed=derive_seed(task.seed, job.attempt, -1),
        ),
    )
    plan = response.plan
    labels = [s.label() for s in plan.steps]
    summary: dict[str, Any] = {
        "plan": labels,
        "backend": response.backend,
        "model": response.model,
        "reasoning": short(plan.reasoning),
        "observation": image,
        **({"observation_top": top_image} if top_image is not None else {}),
        "history": len(history),
    }
    output = {"plan": plan.model_dump(mode="json"), "backend": response.backend, "model": response.model}
    try:
        check_plan(plan, [o.name for o in scene.objects])
    except InvalidPlanError as exc:
        error = ErrorInfo(code=ErrorCode.invalid_plan, message=f"the planner's plan is invalid: {exc}")
        return failed(error, summary=summary, output=output)
    return JobOutcome(
        Status.succeeded,
        summary=summary,
        output=output,
        successors=[step_job(job, plan, 0)],
        progress=[f"attempt {job.attempt}: plan {' -> '.join(labels)} ({response.backend})"],
    )
