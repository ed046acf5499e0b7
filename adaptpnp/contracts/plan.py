"""Plan skeletons, reflections and the planner service's requests and answers."""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated

from pydantic import Field

from adaptpnp.contracts.common import Contract, EncodedImage, ErrorInfo, Pose
from adaptpnp.contracts.observation import Observation, SceneDescription

ParamValue = str | float | int | bool


class Primitive(StrEnum):
    """Action primitives: non-prehensile (push, rotate) and prehensile (grasp, moveto, release)."""

    push = "push"
    rotate = "rotate"
    grasp = "grasp"
    moveto = "moveto"
    release = "release"
    #: A raw end-effector stroke with explicit geometry (``params`` of :class:`adaptpnp.contracts.rollouts.PokeAction`),
    #: no sub-goal: what the MPPI baseline executes. Planners do not offer it (their prompts list the five above).
    poke = "poke"


#: Primitives that act on no object.
OBJECTLESS = frozenset({Primitive.release})
#: Primitives whose step needs a sub-goal pose, sampled in the twin and selected by the planner.
NEEDS_SUBGOAL = frozenset({Primitive.push, Primitive.rotate, Primitive.moveto})


class PlanStep(Contract):
    """One primitive with its discrete parameters, e.g. ``push(box, place="target")``."""

    primitive: Primitive = Field(description="The action primitive.")
    object: str | None = Field(default=None, description="Name of the object acted on (none for release).")
    params: dict[str, ParamValue] = Field(
        default_factory=dict,
        description="Discrete parameters, e.g. {'place': 'target'} or {'place': 'nearest table edge'}.",
    )

    def label(self) -> str:
        """Human form, e.g. ``push(box, place=target)``."""
        args = [self.object] if self.object else []
        args += [f"{k}={v}" for k, v in self.params.items()]
        return f"{self.primitive.value}({', '.join(args)})"


class PlanSkeleton(Contract):
    """A sequence of primitives with discrete parameters, and the reasoning that led to it."""

    steps: list[PlanStep] = Field(min_length=1, max_length=12, description="Primitives in execution order.")
    reasoning: str = Field(default="", max_length=20000, description="Chain of thought recorded with the plan.")


class InvalidPlanError(ValueError):
    """A plan names something the scene does not have."""


def check_plan(plan: PlanSkeleton, object_names: list[str]) -> None:
    """Reject a plan naming an unknown object or missing a required object; messages say what was wrong."""
    known = set(object_names)
    for i, step in enumerate(plan.steps):
        if step.primitive in OBJECTLESS:
            continue
        if step.object is None:
            raise InvalidPlanError(f"step {i} ({step.primitive.value}) needs an object; known objects: {sorted(known)}")
        if step.object not in known:
            raise InvalidPlanError(
                f"step {i} ({step.label()}) names unknown object {step.object!r}; known objects: {sorted(known)}"
            )


class Reflection(Contract):
    """The reflector's explanation of a failure and its advice for the replan."""

    cause: str = Field(description="The likely root cause of the failure.")
    advice: str = Field(description="What the next plan should do differently.")


class AttemptRecord(Contract):
    """What happened in one earlier attempt, as the planner sees it when replanning."""

    attempt: Annotated[int, Field(ge=0)] = Field(description="Attempt number, 0 for the first plan.")
    plan: PlanSkeleton = Field(description="The plan that was tried.")
    failed_step: int | None = Field(default=None, description="Index of the step that failed.")
    error: ErrorInfo | None = Field(default=None, description="The failure reported by the low-level module.")
    reflection: Reflection | None = Field(default=None, description="The reflector's analysis.")


class PlanRequest(Contract):
    """Ask for a plan skeleton."""

    instruction: str = Field(min_length=1, max_length=2000, description="The task instruction.")
    observation: Observation = Field(description="The current observation.")
    history: list[AttemptRecord] = Field(
        default_factory=list, max_length=16, description="Earlier attempts, oldest first."
    )
    seed: int = Field(default=0, description="Seed for any sampling the backend does.")


class ModelUsage(Contract):
    """What a planner answer cost at the model: requests, tokens the server reported, images sent."""

    requests: Annotated[int, Field(ge=0)] = Field(default=0, description="HTTP requests to the model endpoint.")
    prompt_tokens: Annotated[int, Field(ge=0)] = Field(default=0, description="Prompt tokens the server reported.")
    completion_tokens: Annotated[int, Field(ge=0)] = Field(
        default=0, description="Completion tokens the server reported."
    )
    images: Annotated[int, Field(ge=0)] = Field(default=0, description="Images sent (counted per request).")


class PlanResponse(Contract):
    """A plan skeleton and who made it."""

    plan: PlanSkeleton = Field(description="The plan skeleton.")
    backend: str = Field(description="Planner backend that answered.")
    model: str = Field(default="", description="Model name, for VLM backends.")
    usage: ModelUsage | None = Field(default=None, description="Model cost of the answer (VLM backends).")


class ReflectRequest(Contract):
    """Ask the reflector why a step failed."""

    instruction: str = Field(min_length=1, max_length=2000, description="The task instruction.")
    plan: PlanSkeleton = Field(description="The plan that failed.")
    failed_step: Annotated[int, Field(ge=0)] = Field(description="Index of the failed step.")
    error: ErrorInfo = Field(description="The low-level failure.")
    observation: Observation = Field(description="The observation after the failure.")
    history: list[AttemptRecord] = Field(default_factory=list, max_length=16, description="Earlier attempts.")


class ReflectResponse(Contract):
    """The reflector's answer."""

    reflection: Reflection = Field(description="Cause and advice.")
    backend: str = Field(description="Planner backend that answered.")
    usage: ModelUsage | None = Field(default=None, description="Model cost of the answer (VLM backends).")


class CandidateView(Contract):
    """A sub-goal candidate as the selector sees it."""

    index: Annotated[int, Field(ge=0)] = Field(description="Number drawn on the visual prompt.")
    pose: Pose = Field(description="Candidate object pose.")
    image: EncodedImage | None = Field(default=None, description="Visual prompt of the candidate.")
    scores: dict[str, float] = Field(
        default_factory=dict,
        description="The twin's score terms of the candidate in [0, 1], higher is better (Candidate.scores: ik "
        "reachability, target, fixture, grasp, ...), shown to the selector.",
    )


class SelectRequest(Contract):
    """Ask the selector to pick one of the rendered sub-goal candidates."""

    instruction: str = Field(min_length=1, max_length=2000, description="The task instruction.")
    step: PlanStep = Field(description="The current step.")
    next_step: PlanStep | None = Field(default=None, description="The step after it, if any.")
    candidates: list[CandidateView] = Field(min_length=1, max_length=16, description="Rendered candidates.")
    description: SceneDescription = Field(description="The current scene description.")


class SelectResponse(Contract):
    """The selector's choice."""

    index: Annotated[int, Field(ge=0)] = Field(description="Index of the chosen candidate.")
    reasoning: str = Field(default="", description="Why this candidate.")
    backend: str = Field(description="Planner backend that answered.")
    usage: ModelUsage | None = Field(default=None, description="Model cost of the answer (VLM backends).")
