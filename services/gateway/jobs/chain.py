"""The job chain's records: deterministic job ids, successor jobs and per-step seeds.

Successor ids are deterministic (uuid5 of parent id, kind, attempt and step) and the store creates them
at most once, so a redelivered job never duplicates a job or a replan.
"""

from __future__ import annotations

import uuid

from adaptpnp.contracts import Job, JobKind, PlanSkeleton, Status
from adaptpnp.contracts.plan import NEEDS_SUBGOAL
from services.gateway.store import utcnow

#: Namespace of the deterministic job ids.
JOB_NAMESPACE = uuid.UUID("5d6b1d2e-7f0a-4c1e-9a51-3b1f0c2d9e47")


def job_id_for(parent: str, kind: JobKind, attempt: int, step_index: int | None = None) -> str:
    """Deterministic job id: uuid5 of the parent (job or, for the first plan, task) id, kind, attempt, step."""
    return str(uuid.uuid5(JOB_NAMESPACE, f"{parent}/{kind.value}/{attempt}/{step_index}"))


def new_job(
    task_id: str, kind: JobKind, attempt: int, *, step_index: int | None = None, parent_id: str | None = None
) -> Job:
    """A queued job record with its deterministic id (the first plan job keys on the task id)."""
    return Job(
        id=job_id_for(parent_id or task_id, kind, attempt, step_index),
        task_id=task_id,
        kind=kind,
        attempt=attempt,
        step_index=step_index,
        parent_id=parent_id,
        status=Status.queued,
        created_at=utcnow(),
    )


def first_job(task_id: str) -> Job:
    """The plan job of attempt 0 that starts a task."""
    return new_job(task_id, JobKind.plan, 0)


def step_job(parent: Job, plan: PlanSkeleton, index: int) -> Job:
    """The first job of step ``index``: ``sample`` when the step needs a sub-goal, else ``execute``."""
    kind = JobKind.sample if plan.steps[index].primitive in NEEDS_SUBGOAL else JobKind.execute
    return new_job(parent.task_id, kind, parent.attempt, step_index=index, parent_id=parent.id)


def derive_seed(task_seed: int, attempt: int, step_index: int) -> int:
    """Seed of one step's sampling: a fixed function of the task seed, attempt and step."""
    return (task_seed * 1_000_003 + attempt * 10_007 + (step_index + 1) * 101) % (2**31 - 1)
