"""The error taxonomy: every failure code any service reports, and what each one means.

One table states, per code, the HTTP status a service answers when a request fails with it,
whether the reflector may hear it (a failure of the plan or the skills that a replan can fix),
and whether it is an infrastructure failure (the system could not run the task: ``adaptpnp demo``
exits 2 and ``bench`` does not count it against the method). Everything else derives from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class ErrorCode(StrEnum):
    """The closed set of failure codes any service reports. Each comes with a human message."""

    ik_failure = "ik_failure"
    collision = "collision"
    out_of_reach = "out_of_reach"
    no_grasp_found = "no_grasp_found"
    slipped = "slipped"
    push_stalled = "push_stalled"
    object_fell = "object_fell"
    not_grasped = "not_grasped"
    timeout = "timeout"
    no_feasible_subgoal = "no_feasible_subgoal"
    target_not_met = "target_not_met"  # every step ran, but the final pose misses the task target
    invalid_plan = "invalid_plan"
    planner_error = "planner_error"
    invalid_answer = "invalid_answer"  # the VLM's answer was still unusable after the re-ask: a replan may help
    configuration_error = "configuration_error"  # the planner's VLM endpoint is misconfigured (key, model, URL)
    invalid_request = "invalid_request"
    service_unavailable = "service_unavailable"
    internal_error = "internal_error"
    unauthorized = "unauthorized"  # no valid API key or internal token (never a task error)
    rate_limited = "rate_limited"  # the caller's rate limit or concurrent-task bound is reached


@dataclass(frozen=True)
class ErrorClass:
    """What one error code means to the services, the episode loop and the benchmark."""

    http_status: int
    """Status of an HTTP answer that fails a request with this code (skill failures travel in 200 bodies)."""
    reflectable: bool
    """The reflector hears it and a replan may follow; otherwise the task ends with it."""
    infrastructure: bool
    """The system could not run the task (not a failure of the method)."""


_SKILL = ErrorClass(http_status=500, reflectable=True, infrastructure=False)

TAXONOMY: dict[ErrorCode, ErrorClass] = {
    ErrorCode.ik_failure: _SKILL,
    ErrorCode.collision: _SKILL,
    ErrorCode.out_of_reach: _SKILL,
    ErrorCode.no_grasp_found: _SKILL,
    ErrorCode.slipped: _SKILL,
    ErrorCode.push_stalled: _SKILL,
    ErrorCode.object_fell: _SKILL,
    ErrorCode.not_grasped: _SKILL,
    ErrorCode.timeout: ErrorClass(http_status=504, reflectable=True, infrastructure=False),
    ErrorCode.no_feasible_subgoal: ErrorClass(http_status=422, reflectable=True, infrastructure=False),
    ErrorCode.target_not_met: _SKILL,
    ErrorCode.invalid_plan: ErrorClass(http_status=502, reflectable=True, infrastructure=False),
    ErrorCode.planner_error: ErrorClass(http_status=502, reflectable=False, infrastructure=False),
    ErrorCode.invalid_answer: ErrorClass(http_status=502, reflectable=True, infrastructure=False),
    ErrorCode.configuration_error: ErrorClass(http_status=502, reflectable=False, infrastructure=True),
    ErrorCode.invalid_request: ErrorClass(http_status=422, reflectable=False, infrastructure=True),
    ErrorCode.service_unavailable: ErrorClass(http_status=503, reflectable=False, infrastructure=True),
    ErrorCode.internal_error: ErrorClass(http_status=500, reflectable=False, infrastructure=True),
    ErrorCode.unauthorized: ErrorClass(http_status=401, reflectable=False, infrastructure=True),
    ErrorCode.rate_limited: ErrorClass(http_status=429, reflectable=False, infrastructure=True),
}

#: Failures the reflector can reason about; anything else ends the task.
REFLECTABLE = frozenset(code for code, c in TAXONOMY.items() if c.reflectable)
#: Task errors that mean the system could not run the task (exit 2), not that the task failed (exit 1).
INFRASTRUCTURE = frozenset(code for code, c in TAXONOMY.items() if c.infrastructure)


def http_status(code: ErrorCode) -> int:
    """The HTTP status of a request that fails with ``code``."""
    return TAXONOMY[code].http_status


def is_reflectable(code: ErrorCode) -> bool:
    """Whether a failure with ``code`` goes to the reflector (and may be replanned)."""
    return TAXONOMY[code].reflectable


def is_infrastructure(code: ErrorCode) -> bool:
    """Whether a task error with ``code`` means the system could not run the task."""
    return TAXONOMY[code].infrastructure
