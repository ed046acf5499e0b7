"""What every planner backend offers, and how it fails.

A backend is plain Python (no FastAPI): the HTTP app and any in-process caller use it alike. This
module is shared by every backend (``services.planner.backends``, ``services.planner.offline``), so
it sits below them and imports none of them.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from adaptpnp.contracts import (
    CandidateView,
    ErrorCode,
    PlanRequest,
    PlanResponse,
    ReflectRequest,
    ReflectResponse,
    SceneDescription,
    SelectRequest,
    SelectResponse,
)
from adaptpnp.contracts.grounding import GroundRequest, GroundResponse


class PlannerError(Exception):
    """A backend could not answer: a closed-set code and a message that says what was wrong and what to do.

    ``invalid_answer``: the VLM's answer was still unusable after the re-ask (not JSON, wrong shape, unknown
    primitive or object, truncated, refused, ...); reflectable. ``configuration_error``: the VLM endpoint refused
    the key, lacks the model, or is not the API (the message names the setting). ``planner_error``: the offline
    planner ran out of untried plans, or the endpoint rejected the request otherwise. ``service_unavailable``: the
    VLM endpoint could not be reached, kept failing or ran out of time. ``invalid_request``: the request itself
    cannot be answered (e.g. repeated candidate numbers).
    """

    def __init__(self, code: ErrorCode, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


@runtime_checkable
class PlannerBackend(Protocol):
    """Task planner, reflector and sub-goal selector."""

    name: str

    def plan(self, request: PlanRequest) -> PlanResponse:
        """A plan skeleton for the instruction, given the observation and the earlier attempts."""
        ...

    def reflect(self, request: ReflectRequest) -> ReflectResponse:
        """The likely cause of a failed step and advice for the replan."""
        ...

    def select(self, request: SelectRequest) -> SelectResponse:
        """The chosen candidate; ``index`` is always one of the request's candidate numbers."""
        ...

    def ground(self, request: GroundRequest) -> GroundResponse:
        """Region reasoning and 2D grounding of the step's place word: a description and a pixel inside the image.

        An unknown place word raises ``PlannerError(invalid_request)`` naming the known ones (:func:`known_places`).
        """
        ...


def movable_object_names(description: SceneDescription) -> list[str]:
    """Names of the movable objects (role 'object'): the only names a plan step may act on."""
    return [b.name for b in description.bodies if b.role == "object"]


def check_candidates(candidates: list[CandidateView]) -> None:
    """Reject candidate lists whose numbers repeat: a choice by number would be ambiguous."""
    numbers = [c.index for c in candidates]
    repeated = sorted({n for n in numbers if numbers.count(n) > 1})
    if repeated:
        raise PlannerError(
            ErrorCode.invalid_request,
            f"candidate numbers must be unique; repeated: {repeated}. "
            "Number the candidates 0..n-1 as the twin ranks them.",
        )


#: Place words every backend grounds (besides the name of any fixture of the scene), with their meaning.
GENERIC_PLACES: dict[str, str] = {
    "target": "the target pose (or region) of the object",
    "nearest table edge": "the table edge nearest the object (the twin places it overhanging there)",
    "toward target": "a point part-way from the object to its target, inside the arm's reach",
    "nearest fixture": "the foot of the static fixture nearest the object, on the side facing it",
    "aside": "a free spot near the object, out of the way of the task's object and its target, inside the arm's reach",
    "waypoint": "the next corner of a push path to the target around what blocks the straight way, inside the arm's "
    "reach (the target itself once the way is clear)",
}


def normalise_place(word: str) -> str:
    """A place word in canonical form: trimmed, lower case, single spaces."""
    return " ".join(str(word).strip().lower().split())


def fixture_names(description: SceneDescription) -> list[str]:
    """Names of the static fixtures (role 'fixture'): each is a place word too."""
    return [b.name for b in description.bodies if b.role == "fixture"]


def known_places(description: SceneDescription) -> list[str]:
    """Every place word the scene can ground: the generic ones, then the fixtures' names."""
    return [*GENERIC_PLACES, *fixture_names(description)]


def check_place(request: GroundRequest) -> str:
    """The step's place word in canonical form; ``PlannerError(invalid_request)`` naming the known words otherwise.

    Also checks the step acts on one of the scene's movable objects (the region is found relative to it).
    """
    d = request.observation.description
    step = request.step
    objects = movable_object_names(d)
    if step.object is None or step.object not in objects:
        raise PlannerError(
            ErrorCode.invalid_request,
            f"step {step.label()} must act on one of the scene's movable objects ({', '.join(objects) or 'none'}) "
            "for its place to be grounded",
        )
    known = known_places(d)
    raw = step.params.get("place")
    if raw is None or isinstance(raw, bool) or not isinstance(raw, str):
        raise PlannerError(
            ErrorCode.invalid_request,
            f"step {step.label()} has no place word to ground (params['place']); give one of: {', '.join(known)}",
        )
    place = normalise_place(raw)
    if place not in known:
        raise PlannerError(
            ErrorCode.invalid_request,
            f"unknown place word {raw!r} in step {step.label()}; the known place words are: {', '.join(known)}",
        )
    return place
