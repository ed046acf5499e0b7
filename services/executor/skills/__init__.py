"""The executor's skill library: one module per primitive, plain Python over a (World, Arm) pair.

Each skill drives the object from its current pose towards the sub-goal and returns a
:class:`~services.executor.skills.base.SkillResult`: success, or a closed-set error code with a
message. :func:`run_step` maps a :class:`~adaptpnp.contracts.execution.StepRequest` onto them;
requests that cannot be executed as written (an unknown object, a missing sub-goal) raise
:class:`StepRequestError` before anything moves.
"""

from __future__ import annotations

from adaptpnp.contracts.common import ErrorCode
from adaptpnp.contracts.execution import StepRequest
from adaptpnp.contracts.plan import NEEDS_SUBGOAL, OBJECTLESS, Primitive
from adaptpnp.sim.world import World
from services.executor.arm import Arm
from services.executor.skills.base import SkillResult
from services.executor.skills.grasp import grasp
from services.executor.skills.moveto import moveto
from services.executor.skills.push import PushConfig, push
from services.executor.skills.release import release
from services.executor.skills.rotate import rotate
from services.executor.skills.tool import tool_push


class StepRequestError(ValueError):
    """A step request that cannot be executed as written; the message says what to fix."""


def validate_step(world: World, request: StepRequest) -> None:
    """Raise :class:`StepRequestError` for an unknown object or a missing sub-goal."""
    step = request.step
    if step.primitive not in OBJECTLESS:
        if step.object is None:
            raise StepRequestError(
                f"{step.primitive.value} needs an object; movable objects: {', '.join(world.object_names)}"
            )
        if step.object not in world.object_names:
            raise StepRequestError(
                f"step {step.label()} names unknown object {step.object!r}; movable objects: "
                f"{', '.join(world.object_names)}"
            )
    if step.primitive in NEEDS_SUBGOAL and request.subgoal is None:
        raise StepRequestError(
            f"{step.primitive.value} needs a sub-goal pose ('subgoal'); sample one in the twin first"
        )


def run_step(world: World, arm: Arm, request: StepRequest, *, seed: int = 0) -> SkillResult:
    """Execute one plan step with the matching skill (validates the request first)."""
    validate_step(world, request)
    step = request.step
    if step.primitive is Primitive.push and step.params.get("tool"):
        assert step.object is not None and request.subgoal is not None
        return tool_push(
            world,
            arm,
            step.object,
            request.subgoal,
            str(step.params["tool"]),
            position_tolerance_m=request.position_tolerance_m,
            time_budget_s=request.time_budget_s,
        )
    if step.primitive is Primitive.push:
        assert step.object is not None and request.subgoal is not None
        return push(
            world,
            arm,
            step.object,
            request.subgoal,
            position_tolerance_m=request.position_tolerance_m,
            orientation_tolerance_deg=request.orientation_tolerance_deg,
            time_budget_s=request.time_budget_s,
            seed=seed,
        )
    if step.primitive is Primitive.grasp:
        assert step.object is not None
        return grasp(world, arm, step.object)
    if step.primitive is Primitive.moveto:
        assert step.object is not None and request.subgoal is not None
        return moveto(world, arm, step.object, request.subgoal)
    if step.primitive is Primitive.release:
        return release(world, arm)
    if step.primitive is Primitive.rotate:
        assert step.object is not None and request.subgoal is not None
        return rotate(world, arm, step.object, request.subgoal, time_budget_s=request.time_budget_s, seed=seed)
    return SkillResult.fail(
        ErrorCode.invalid_plan,
        f"this executor has no {step.primitive.value} skill yet; plan with push, grasp, moveto and release",
    )


__all__ = [
    "NEEDS_SUBGOAL",
    "PushConfig",
    "SkillResult",
    "StepRequestError",
    "grasp",
    "moveto",
    "push",
    "release",
    "rotate",
    "run_step",
    "validate_step",
]
