"""What every planner backend offers, and how it fails.

A backend is plain Python (no FastAPI): the HTTP app and any in-process caller use it alike.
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


class PlannerError(Exception):
    """A backend could not answer: a closed-set code and a message that says what was wrong and what to do.

    ``planner_error``: the VLM's answer was unusable (not JSON, wrong shape, unknown primitive or object, ...)
    or the offline planner ran out of untried plans. ``service_unavailable``: the VLM endpoint could not be
    reached or kept failing. ``invalid_request``: the request itself cannot be answered (e.g. repeated
    candidate numbers).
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
