"""Grounding a step's place word to a world anchor (part of the ``sample`` job, not a job of its own).

The planner grounds the place (``POST /v1/ground``: region reasoning, then a pixel of an observation image);
the pixel is back-projected through the depth image and camera of the view it is in (the main one, or the
top-down one where the main view cannot see the place) to a world point (:func:`adaptpnp.camera.back_project`).
A place the planner cannot ground (its 422, e.g. an unknown word) is ``invalid_plan``; a pixel outside the image
``invalid_request``; a pixel on the background (no depth) ``no_feasible_subgoal``.
"""

from __future__ import annotations

from typing import Any

from adaptpnp.camera import back_project, mark_pixel
from adaptpnp.contracts import ErrorCode, ErrorInfo, Job, Observation, PlanStep, Task
from adaptpnp.contracts.grounding import GroundRequest, GroundResponse
from adaptpnp.contracts.observation import view_of
from adaptpnp.contracts.plan import NEEDS_SUBGOAL
from services.common.clients import ServiceCallError
from services.gateway.jobs.context import JobContext, short

#: The place word the gateway resolves itself, to the scene's target pose or region; others are grounded.
TARGET_PLACE = "target"


class GroundingError(Exception):
    """A step's place could not be grounded to a world anchor; ``error`` says why, ``summary`` what was tried."""

    def __init__(self, error: ErrorInfo, summary: dict[str, Any]) -> None:
        super().__init__(error.message)
        self.error = error
        self.summary = summary


def without_depth(obs: Observation) -> Observation:
    """The observation without its depth images (the planner points into colour images; depth stays here)."""
    top = None if obs.top is None else obs.top.model_copy(update={"depth": None})
    return obs.model_copy(update={"depth": None, "top": top})


def needs_grounding(step: PlanStep) -> bool:
    """Whether the step's sub-goal anchor comes from grounding: a sampled step with a place other than the target."""
    place = step.params.get("place")
    return step.primitive in NEEDS_SUBGOAL and place is not None and place != TARGET_PLACE


def ground(
    ctx: JobContext, job: Job, task: Task, step: PlanStep, obs: Observation, prefix: str
) -> tuple[tuple[float, float, float], dict[str, Any]]:
    """The world point the planner grounds the step's place to, and a summary of the grounding.

    ``obs`` is fetched with depth for the back-projection; the planner gets it without. The observation image
    with the grounded pixel marked is saved as ``<prefix>-grounding.png``. :class:`GroundingError` when the
    place cannot be grounded.
    """
    place = step.params.get("place")
    summary: dict[str, Any] = {"place": place}
    try:
        request = GroundRequest(instruction=task.instruction, step=step, observation=without_depth(obs))
        answer: GroundResponse = ctx.ask(job, "ground", ctx.clients.planner.ground, request)
    except ServiceCallError as exc:
        if exc.status != 422:
            raise
        error = ErrorInfo(
            code=ErrorCode.invalid_plan,
            message=f"the planner cannot ground place {place!r} of {step.label()}: {exc.error.message}",
        )
        raise GroundingError(error, summary) from exc
    u, v = answer.pixel
    summary.update(
        region=short(answer.region),
        pixel=[round(u, 2), round(v, 2)],
        view=answer.view,
        backend=answer.backend,
        model=answer.model,
        backend_anchor=None if answer.anchor is None else [round(c, 4) for c in answer.anchor],
        reasoning=short(answer.reasoning),
    )
    try:
        seen = view_of(obs, answer.view)
    except ValueError as exc:
        error = ErrorInfo(
            code=ErrorCode.invalid_request,
            message=f"the planner grounded place {place!r} of {step.label()} in the {answer.view!r} view: {exc}",
        )
        raise GroundingError(error, summary) from exc
    summary["image"] = ctx.save_png(task.id, f"{prefix}-grounding.png", mark_pixel(seen.rgb, (u, v)))
    k = seen.camera.intrinsics
    if not (0 <= u <= k.width - 1 and 0 <= v <= k.height - 1):
        error = ErrorInfo(
            code=ErrorCode.invalid_request,
            message=f"the planner grounded place {place!r} of {step.label()} ({answer.region}) to pixel "
            f"({u:.1f}, {v:.1f}), outside the {k.width}x{k.height} image of the {answer.view!r} view",
        )
        raise GroundingError(error, summary)
    try:
        point = back_project(obs, (u, v), answer.view)
    except ValueError as exc:
        error = ErrorInfo(
            code=ErrorCode.no_feasible_subgoal,
            message=f"cannot back-project place {place!r} of {step.label()} ({answer.region}): {exc}",
        )
        raise GroundingError(error, summary) from exc
    anchor = (float(point[0]), float(point[1]), float(point[2]))
    summary["anchor"] = [round(c, 4) for c in anchor]
    return anchor, summary
