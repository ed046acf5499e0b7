"""The oracle planner: the known-correct plan skeleton of each benchmark task (like ravens' oracles).

It finds the registered task of the scene from its name (``description.scene_name``, ``"<task>-<seed>"``:
:func:`adaptpnp.benchmarks.task_for_scene`) and answers with the task's ``oracle_plan(description)``
(:attr:`adaptpnp.benchmarks.BenchmarkTask.oracle_plan`). Everything after it — sub-goal sampling in the
twin and the skills in the executor — is the real pipeline, so a benchmark run with the oracle measures
the tasks and the skills, not the planner.

On a replan the oracle answers with the same plan: it is known to be right, so a failure is the skills'
fault and is reported as such (the reflection says what failed, the plan does not change). A scene with
no registered oracle (a custom scene under another name, a task registered without ``oracle_plan``) is a
``PlannerError(planner_error)``. Selection is the offline selector's (nearest the target for
``place="target"``, else the twin's best-ranked candidate).
"""

from __future__ import annotations

from adaptpnp.benchmarks import REGISTRY, OraclePlan, task_for_scene, task_of_scene
from adaptpnp.contracts import (
    ErrorCode,
    InvalidPlanError,
    PlanRequest,
    PlanResponse,
    PlanSkeleton,
    Reflection,
    ReflectRequest,
    ReflectResponse,
    SelectRequest,
    SelectResponse,
    check_plan,
)
from services.planner.base import PlannerError, movable_object_names
from services.planner.offline import selector


def oracle_for(scene_name: str) -> OraclePlan:
    """The registered task's ``oracle_plan`` for a scene name; ``PlannerError(planner_error)`` when there is none."""
    task = task_for_scene(scene_name)
    if task is None:
        raise PlannerError(
            ErrorCode.planner_error,
            f"no oracle for scene {scene_name!r}: the oracle knows only benchmark scenes named '<task>-<seed>' "
            f"with a registered task ({', '.join(sorted(REGISTRY))}); use the offline or openai backend "
            "for other scenes",
        )
    if task.oracle_plan is None:
        raise PlannerError(
            ErrorCode.planner_error,
            f"no oracle for scene {scene_name!r}: benchmark task {task.name!r} defines no oracle_plan(description); "
            "register one with the task (BenchmarkTask.oracle_plan) or use the offline backend",
        )
    return task.oracle_plan


class OracleBackend:
    """Scripted planner for the benchmark tasks; reflection is factual, selection is the offline selector's."""

    name = "oracle"

    def plan(self, request: PlanRequest) -> PlanResponse:
        d = request.observation.description
        oracle = oracle_for(d.scene_name)
        plan = oracle(d)
        try:
            check_plan(plan, movable_object_names(d))
        except InvalidPlanError as exc:
            msg = f"the oracle of scene {d.scene_name!r} names something the scene lacks: {exc}"
            raise PlannerError(ErrorCode.planner_error, msg) from exc
        task = task_of_scene(d.scene_name)
        lines = [f"Oracle plan of benchmark task '{task}' (scene {d.scene_name}): the known-correct skeleton."]
        if request.history:
            last = request.history[-1]
            err = f"{last.error.code.value}: {last.error.message}" if last.error else "the goal was not met"
            lines.append(
                f"Attempt {last.attempt} failed ({err}); the oracle's plan is known to be right, so the same plan is "
                "tried again from the current state: the failure was the skills'."
            )
        if plan.reasoning:
            lines.append(plan.reasoning)
        lines.append("Plan: " + " -> ".join(s.label() for s in plan.steps))
        return PlanResponse(
            plan=PlanSkeleton(steps=plan.steps, reasoning="\n".join(lines)), backend=self.name, model=f"oracle:{task}"
        )

    def reflect(self, request: ReflectRequest) -> ReflectResponse:
        steps = request.plan.steps
        if request.failed_step >= len(steps):
            raise PlannerError(
                ErrorCode.invalid_request,
                f"failed_step {request.failed_step} is past the plan's last step ({len(steps) - 1})",
            )
        step = steps[request.failed_step]
        cause = (
            f"Step {request.failed_step} ({step.label()}) of the oracle plan failed with "
            f"{request.error.code.value}: {request.error.message}"
        )
        advice = (
            "The oracle plan is known to be correct; retry it from the current state (a skill failed, not the plan)."
        )
        return ReflectResponse(reflection=Reflection(cause=cause, advice=advice), backend=self.name)

    def select(self, request: SelectRequest) -> SelectResponse:
        return selector.select(request, backend=self.name)
