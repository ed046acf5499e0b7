"""The executor's skill library: one module per primitive, plain Python over a (World, Arm) pair.

Each skill drives the object from its current pose towards the sub-goal and returns a
:class:`~services.executor.skills.base.SkillResult`: success, or a closed-set error code with a
message. :func:`run_step` maps a :class:`~adaptpnp.contracts.execution.StepRequest` onto them;
requests that cannot be executed as written (an unknown object, a missing sub-goal) raise
:class:`StepRequestError` before anything moves.
"""

from __future__ import annotations

from collections.abc import Callable

from adaptpnp.contracts.common import ErrorCode
from adaptpnp.contracts.execution import StepRequest
from adaptpnp.contracts.plan import NEEDS_SUBGOAL, OBJECTLESS, Primitive
from adaptpnp.contracts.rollouts import PokeAction
from adaptpnp.sim.world import World
from services.executor.arm import Arm
from services.executor.skills.base import SkillResult
from services.executor.skills.grasp import grasp
from services.executor.skills.moveto import moveto
from services.executor.skills.poke import poke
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


def _push(world: World, arm: Arm, request: StepRequest, seed: int) -> SkillResult:
    step = request.step
    assert step.object is not None and request.subgoal is not None
    if step.params.get("tool"):
        return tool_push(
            world,
            arm,
            step.object,
            request.subgoal,
            str(step.params["tool"]),
            position_tolerance_m=request.position_tolerance_m,
            time_budget_s=request.time_budget_s,
        )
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


def _grasp(world: World, arm: Arm, request: StepRequest, seed: int) -> SkillResult:
    assert request.step.object is not None
    return grasp(world, arm, request.step.object)


def _moveto(world: World, arm: Arm, request: StepRequest, seed: int) -> SkillResult:
    assert request.step.object is not None and request.subgoal is not None
    return moveto(world, arm, request.step.object, request.subgoal)


def _release(world: World, arm: Arm, request: StepRequest, seed: int) -> SkillResult:
    return release(world, arm)


def _rotate(world: World, arm: Arm, request: StepRequest, seed: int) -> SkillResult:
    assert request.step.object is not None and request.subgoal is not None
    return rotate(world, arm, request.step.object, request.subgoal, time_budget_s=request.time_budget_s, seed=seed)


def _poke(world: World, arm: Arm, request: StepRequest, seed: int) -> SkillResult:
    assert request.step.object is not None
    try:
        action = PokeAction.from_params(request.step.params)
    except ValueError as exc:
        return SkillResult.fail(ErrorCode.invalid_plan, f"bad poke step: {exc}")
    return poke(world, arm, request.step.object, action)


#: A skill: runs one validated step on the arm; ``seed`` seeds whatever the skill draws at random.
Skill = Callable[[World, Arm, StepRequest, int], SkillResult]

#: The skill of each primitive (a push with ``params.tool`` is a tool stroke). A new skill registers here.
SKILLS: dict[Primitive, Skill] = {
    Primitive.push: _push,
    Primitive.rotate: _rotate,
    Primitive.grasp: _grasp,
    Primitive.moveto: _moveto,
    Primitive.release: _release,
    Primitive.poke: _poke,
}


def run_step(world: World, arm: Arm, request: StepRequest, *, seed: int = 0) -> SkillResult:
    """Execute one plan step with the primitive's registered skill (validates the request first)."""
    validate_step(world, request)
    skill = SKILLS.get(request.step.primitive)
    if skill is None:
        return SkillResult.fail(
            ErrorCode.invalid_plan,
            f"this executor has no {request.step.primitive.value} skill; it has {', '.join(SKILLS)}",
        )
    return skill(world, arm, request, seed)


__all__ = [
    "SKILLS",
    "PushConfig",
    "Skill",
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
