"""The ``reflect`` job: free the hand, ask the reflector why the attempt failed, then replan or end the task.

When a replan follows and the attempt's executed steps may have left something in the hand (a grasp or a
tool push without a release after it), the executor first gets a ``release`` (open, withdraw, lift;
``step_id`` = the reflect job id + ``-release``) so the replan starts with a free hand. The reflection is
recorded as the attempt's :class:`AttemptRecord`, the history of later plans. With replans left, the
``plan`` job of the next attempt follows; otherwise the task fails, with the final pose evaluated
against the target and every attempt's error in its message.

The reflector is asked only when a replan follows: after the last attempt nothing would use its answer, and a
failing call there must not replace the task's real errors. An attempt whose plan job failed without a plan
(the VLM's answer was still invalid after the re-ask, ``invalid_answer``) is recorded without asking the
reflector: the next plan hears the error in its history. A reflection call that fails with a reflectable code
(an invalid reflection, a timeout) does not end the task: the replan goes ahead without a reflection.
"""

from __future__ import annotations

from typing import Any

from adaptpnp.contracts import (
    AttemptRecord,
    Job,
    JobKind,
    PlanSkeleton,
    PlanStep,
    Primitive,
    ReflectRequest,
    SceneSpec,
    Status,
    StepRequest,
    Task,
)
from adaptpnp.errors import REFLECTABLE
from services.common.clients import ServiceCallError
from services.gateway.jobs.chain import new_job
from services.gateway.jobs.context import JobContext, JobOutcome, short
from services.gateway.jobs.evaluation import evaluate_target
from services.gateway.store import TaskUpdate


def held_after(ctx: JobContext, task_id: str, attempt: int, plan: PlanSkeleton) -> str | None:
    """What the hand may still hold after an attempt's executed steps (None: nothing).

    A grasp that succeeded takes its object, a tool push that ran (even one that failed: the tool skill grasps
    the tool first) takes its tool, a release (even a failed one: it opens the fingers first) lets go.
    """
    held: str | None = None
    jobs = sorted(ctx.jobs(task_id, JobKind.execute, attempt), key=lambda j: j.step_index or 0)
    for j in jobs:
        if j.status not in (Status.succeeded, Status.failed) or j.step_index is None:
            continue
        step = plan.steps[j.step_index]
        if step.primitive is Primitive.release:
            held = None
        elif step.primitive is Primitive.grasp and j.status is Status.succeeded:
            held = step.object
        elif step.primitive is Primitive.push and step.params.get("tool"):
            held = str(step.params["tool"])
    return held


def release_held(ctx: JobContext, job: Job, task: Task, plan: PlanSkeleton) -> dict[str, Any] | None:
    """Before a replan: open the hand if the failed attempt left something in it, so the next plan starts free.

    The executor's release opens the fingers where the hand is, withdraws and lifts it, then checks the object
    rests on the table. Its ``step_id`` derives from the reflect job's id, so a redelivered reflect job releases
    once. The outcome is recorded, never fatal: the reflection and the replan see the state it leaves.
    """
    held = held_after(ctx, task.id, job.attempt, plan)
    if held is None:
        return None
    step = PlanStep(primitive=Primitive.release)
    try:
        feedback = ctx.clients.executor.step(task.id, StepRequest(step_id=f"{job.id}-release", step=step))
    except ServiceCallError as exc:
        return {"held": held, "success": False, "error": exc.error.model_dump(mode="json")}
    out: dict[str, Any] = {"held": held, "success": feedback.success}
    if feedback.error is not None:
        out["error"] = feedback.error.model_dump(mode="json")
    return out


def run_reflect(ctx: JobContext, job: Job, task: Task, scene: SceneSpec) -> JobOutcome:
    """Reflect on the failed parent job; the next attempt's ``plan`` job follows while replans are left."""
    failed = ctx.store.get_job(job.parent_id or "")
    if failed is None or failed.error is None:
        raise RuntimeError(f"reflect job {job.id} finds no failed job {job.parent_id} with an error")
    stored = ctx.plan_of(task.id, job.attempt)
    planless = stored is None  # the plan job failed without a plan: nothing ran, nothing to reflect on
    plan = stored if stored is not None else PlanSkeleton(steps=[PlanStep(primitive=Primitive.release)])
    failed_step = None if planless else (failed.step_index if failed.step_index is not None else 0)
    max_replans = task.options.max_replans
    replan = job.attempt < max_replans
    released = release_held(ctx, job, task, plan) if replan and not planless else None
    obs = ctx.observe(task.id)
    image = ctx.save_png(task.id, f"attempt{job.attempt}-reflect-observation.png", obs.rgb)
    history = ctx.history(task.id, job.attempt)
    reflection = None
    backend = None
    skipped = "no replan follows" if not replan else ("no plan to reflect on" if planless else None)
    if skipped is None:
        try:
            response = ctx.ask(
                job,
                "reflect",
                ctx.clients.planner.reflect,
                ReflectRequest(
                    instruction=task.instruction,
                    plan=plan,
                    failed_step=failed_step or 0,
                    error=failed.error,
                    observation=obs,
                    history=history,
                ),
            )
        except ServiceCallError as exc:
            if exc.error.code not in REFLECTABLE:
                raise
            skipped = f"the reflection failed ({exc.error.code.value}: {short(exc.error.message)})"
        else:
            reflection, backend = response.reflection, response.backend
    record = AttemptRecord(
        attempt=job.attempt, plan=plan, failed_step=failed_step, error=failed.error, reflection=reflection
    )
    summary: dict[str, Any] = {
        "failed_step": failed_step,
        "error": failed.error.model_dump(mode="json"),
        "cause": short(reflection.cause) if reflection else "",
        "advice": short(reflection.advice) if reflection else "",
        "backend": backend,
        "observation": image,
        **({"reflection_skipped": skipped} if skipped else {}),
        **({"released": released} if released is not None else {}),
    }
    output = {"record": record.model_dump(mode="json")}
    if replan:
        why = reflection.cause if reflection else f"{failed.error.code.value}: {short(failed.error.message)}"
        progress = [f"attempt {job.attempt} failed: {why}; replanning ({job.attempt + 1} of {max_replans})"]
        if released is not None:
            progress.insert(0, f"attempt {job.attempt}: released {released['held']!r} before replanning")
        return JobOutcome(
            Status.succeeded,
            summary=summary,
            output=output,
            successors=[new_job(task.id, JobKind.plan, job.attempt + 1, parent_id=job.id)],
            progress=progress,
        )
    verdict = evaluate_target(scene, obs.object_poses)
    errors = [f"attempt {r.attempt}: {r.error.code.value}: {r.error.message}" for r in [*history, record] if r.error]
    message = f"failed after {job.attempt} replans (max {max_replans}); " + "; ".join(errors)
    return JobOutcome(
        Status.succeeded,
        summary=summary,
        output=output,
        task_update=TaskUpdate(
            status=Status.failed,
            error=failed.error,
            result=verdict.result(success=False, replans=job.attempt, message=message),
            message=message,
        ),
        progress=[f"no replans left: {message}"],
    )
