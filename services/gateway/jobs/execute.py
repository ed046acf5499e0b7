"""The ``execute`` job: the executor runs one step toward its sub-goal.

The executor dedupes by ``step_id`` = the job id, so a redelivered job never moves the arm twice. The
sub-goal is the pose chosen before (``select``, or the keypoint ablation's ``sample``) for a step that
needs one; grasp's is the object's current pose; release has none. After the last step the task is
evaluated against the scene target (:mod:`.evaluation`); a miss is a failure of the last step
(``target_not_met``). A push or rotate that fails with its object already resting on the target ends the task as
succeeded (the message says which step stopped and why).
"""

from __future__ import annotations

from typing import Any

from adaptpnp.contracts import (
    ErrorCode,
    ErrorInfo,
    ExecutionFeedback,
    Job,
    PlanStep,
    Pose,
    SceneSpec,
    Status,
    StepRequest,
    Task,
)
from adaptpnp.contracts.plan import NEEDS_SUBGOAL, OBJECTLESS, Primitive
from services.gateway.jobs.chain import step_job
from services.gateway.jobs.context import JobContext, JobOutcome, failed, pose_brief
from services.gateway.jobs.evaluation import TargetEvaluation, evaluate_target
from services.gateway.store import TaskUpdate


def subgoal_of(ctx: JobContext, job: Job, task: Task, step: PlanStep) -> Pose | None:
    """The pose the step drives its object to: the parent job's chosen pose, the current pose, or None."""
    if step.primitive in NEEDS_SUBGOAL:
        chosen = ctx.store.get_output(job.parent_id or "")
        if not chosen or "pose" not in chosen:
            raise RuntimeError(f"execute job {job.id} finds no chosen sub-goal from its select job {job.parent_id}")
        return Pose.model_validate(chosen["pose"])
    if step.primitive in OBJECTLESS or step.object is None:
        return None
    return ctx.state(task.id).object_poses.get(step.object)


def run_execute(ctx: JobContext, job: Job, task: Task, scene: SceneSpec) -> JobOutcome:
    """Execute step ``job.step_index``; the next step's job follows, or after the last one the task's verdict."""
    plan = ctx.require_plan(job)
    index = job.step_index or 0
    step = plan.steps[index]
    subgoal = subgoal_of(ctx, job, task, step)
    feedback: ExecutionFeedback = ctx.clients.executor.step(
        task.id, StepRequest(step_id=job.id, step=step, subgoal=subgoal)
    )
    summary: dict[str, Any] = {
        "step": step.label(),
        "subgoal": None if subgoal is None else pose_brief(subgoal),
        "success": feedback.success,
        "position_error_m": feedback.position_error_m,
        "orientation_error_deg": feedback.orientation_error_deg,
        "actions": feedback.actions,
        "sim_time_s": round(feedback.sim_time_s, 3),
    }
    output = {"feedback": feedback.model_dump(mode="json")}
    if not feedback.success:
        error = feedback.error or ErrorInfo(
            code=ErrorCode.internal_error, message=f"the executor reported step {index} failed without a reason"
        )
        if step.primitive in NON_PREHENSILE:  # the object rests where it was left: perhaps on the target already
            verdict = evaluate_target(scene, feedback.object_poses)
            if verdict.success:
                summary["target"] = verdict.message
                message = (
                    f"target reached in attempt {job.attempt}: {verdict.message} (step {index}, {step.label()}, "
                    f"stopped with {error.code.value}, but the object already rests on its target)"
                )
                return _reached(summary, output, verdict, job, message)
        return failed(error, summary=summary, output=output)
    if index + 1 < len(plan.steps):
        return JobOutcome(
            Status.succeeded,
            summary=summary,
            output=output,
            successors=[step_job(job, plan, index + 1)],
            progress=[f"attempt {job.attempt} step {index}: {step.label()} done"],
        )
    verdict = evaluate_target(scene, feedback.object_poses)
    summary["target"] = verdict.message
    if not verdict.success:
        error = ErrorInfo(
            code=ErrorCode.target_not_met,
            message=f"every step of attempt {job.attempt} ran, but the target is not met: {verdict.message}",
        )
        return failed(error, summary=summary, output=output)
    return _reached(summary, output, verdict, job, f"target reached in attempt {job.attempt}: {verdict.message}")


#: Steps after which the object is left resting, not held: when one fails with the target already met (a push
#: stalled on its last centimetres inside the tolerance), the task has succeeded and no replan should disturb it.
NON_PREHENSILE = frozenset({Primitive.push, Primitive.rotate})


def _reached(
    summary: dict[str, Any], output: dict[str, Any], verdict: TargetEvaluation, job: Job, message: str
) -> JobOutcome:
    """The outcome that ends the task as succeeded with ``verdict``'s errors."""
    return JobOutcome(
        Status.succeeded,
        summary=summary,
        output=output,
        task_update=TaskUpdate(
            status=Status.succeeded,
            result=verdict.result(success=True, replans=job.attempt, message=message),
            message=message,
        ),
        progress=[message],
    )
