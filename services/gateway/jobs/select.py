"""The ``select`` job: the planner's selector picks one of the rendered sub-goal candidates.

The candidates come from the parent ``sample`` job's output (at most 16 are shown); the chosen pose is
the step's sub-goal and the ``execute`` job follows. A choice outside the offered indices is a
``planner_error``.
"""

from __future__ import annotations

from adaptpnp.contracts import (
    Candidate,
    CandidateView,
    ErrorCode,
    ErrorInfo,
    Job,
    JobKind,
    SceneDescription,
    SceneSpec,
    SelectRequest,
    Status,
    Task,
)
from services.gateway.jobs.chain import new_job
from services.gateway.jobs.context import JobContext, JobOutcome, failed, pose_brief, short


def run_select(ctx: JobContext, job: Job, task: Task, scene: SceneSpec) -> JobOutcome:
    """Select the sub-goal of step ``job.step_index`` among its sampled candidates."""
    plan = ctx.require_plan(job)
    index = job.step_index or 0
    step = plan.steps[index]
    sampled = ctx.store.get_output(job.parent_id or "")
    if not sampled:
        raise RuntimeError(f"select job {job.id} finds no candidates from its sample job {job.parent_id}")
    candidates = [Candidate.model_validate(c) for c in sampled["candidates"]]
    description = SceneDescription.model_validate(sampled["description"])
    views = [CandidateView(index=c.index, pose=c.pose, image=c.image, scores=c.scores) for c in candidates]
    response = ctx.ask(
        job,
        "select",
        ctx.clients.planner.select,
        SelectRequest(
            instruction=task.instruction,
            step=step,
            next_step=plan.steps[index + 1] if index + 1 < len(plan.steps) else None,
            candidates=views[:16],
            description=description,
        ),
    )
    chosen = next((c for c in candidates if c.index == response.index), None)
    if chosen is None:
        error = ErrorInfo(
            code=ErrorCode.planner_error,
            message=f"the selector chose candidate {response.index}, but only "
            f"{[c.index for c in candidates]} were offered",
        )
        return failed(error, summary={"index": response.index, "backend": response.backend})
    summary = {
        "step": step.label(),
        "index": chosen.index,
        "pose": pose_brief(chosen.pose),
        "score": round(chosen.score, 4),
        "reasoning": short(response.reasoning),
        "backend": response.backend,
    }
    return JobOutcome(
        Status.succeeded,
        summary=summary,
        output={"index": chosen.index, "pose": chosen.pose.model_dump(mode="json")},
        successors=[new_job(task.id, JobKind.execute, job.attempt, step_index=index, parent_id=job.id)],
        progress=[f"attempt {job.attempt} step {index}: chose sub-goal {chosen.index}"],
    )
