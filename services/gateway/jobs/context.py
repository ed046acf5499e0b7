"""What a job handler runs with and what it returns (below every job kind).

:class:`JobContext` holds the records (the store), the planner, twin and executor clients, the artefact
folder and the task's planning budget; every job kind's handler is a function of a context and the job's
records that returns a :class:`JobOutcome`, which the runner commits.

Planning budget: every planner call of a task (plan, reflect, select, ground) goes through
:meth:`JobContext.ask`, which times it; each job records its planner time in its summary (``planning_s``).
A task's planner calls share one budget (``planning_budget_s``, the gateway setting
``GATEWAY_PLANNING_BUDGET_S``; the planner's own ``PLANNER_BUDGET_S`` bounds a single call): a call that
starts with the budget spent, or whose answer arrives after it ran out, raises :class:`PlanningBudgetError`
with a ``timeout`` error saying how much was spent over how many jobs, and the runner ends the task
``failed`` with no reflection (a reflection would be one more planner call).
"""

from __future__ import annotations

import base64
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from adaptpnp.contracts import (
    AttemptRecord,
    EncodedImage,
    EpisodeState,
    ErrorCode,
    ErrorInfo,
    Job,
    JobKind,
    Observation,
    PlanSkeleton,
    Pose,
    Status,
)
from adaptpnp.geometry import heading_of
from services.common.clients import Clients
from services.gateway.store import Store, TaskUpdate

log = logging.getLogger("adaptpnp.gateway.loop")

#: Longest free text (reasoning) copied into a job summary.
SUMMARY_TEXT_CHARS = 600

#: Job-summary key of the seconds a job spent waiting on planner calls.
PLANNING_S_KEY = "planning_s"
#: Job-summary key of the model usage (requests, prompt/completion tokens, images) of a job's planner calls.
USAGE_KEY = "model_usage"


class PlanningBudgetError(Exception):
    """The task's planner calls have spent its planning budget; ``error`` is the task's failure."""

    def __init__(self, error: ErrorInfo) -> None:
        super().__init__(error.message)
        self.error = error


@dataclass
class JobOutcome:
    """What one job decided: its status, summary, output, successor jobs, task update and progress lines.

    The runner commits it in one store transaction (``Store.finish_job``).
    """

    status: Status
    summary: dict[str, Any] = field(default_factory=dict)
    error: ErrorInfo | None = None
    output: dict[str, Any] | None = None
    successors: list[Job] = field(default_factory=list)
    task_update: TaskUpdate | None = None
    progress: list[str] = field(default_factory=list)


def failed(
    error: ErrorInfo, *, summary: dict[str, Any] | None = None, output: dict[str, Any] | None = None
) -> JobOutcome:
    """The job failed with ``error``; the runner decides whether the reflector hears it or the task ends."""
    return JobOutcome(Status.failed, summary=summary or {}, error=error, output=output, progress=[])


def short(text: str, limit: int = SUMMARY_TEXT_CHARS) -> str:
    """``text`` cut to ``limit`` characters (with an ellipsis) for a job summary."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def pose_brief(pose: Pose) -> dict[str, Any]:
    """A pose as a job summary shows it: position (4 decimals) and heading in degrees."""
    return {
        "position": [round(v, 4) for v in pose.position],
        "yaw_deg": round(math.degrees(heading_of(pose.orientation)), 2),
    }


class JobContext:
    """The records, clients, artefact folder and planning budget a job handler works with.

    ``store`` holds the records, ``clients`` are the planner, twin and executor clients
    (``services.common.clients.Clients`` or objects with the same methods), ``artifact_dir`` is where images
    are written (``<artifact_dir>/<task_id>/<name>.png``). ``planning_budget_s`` is the wall time all planner
    calls of one task may take together (None: unbounded), measured with ``clock`` (seconds, monotonic).
    """

    def __init__(
        self,
        store: Store,
        clients: Clients,
        artifact_dir: str | Path,
        *,
        planning_budget_s: float | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.store = store
        self.clients = clients
        self.artifact_dir = Path(artifact_dir)
        self.planning_budget_s = planning_budget_s
        self.clock = clock
        self._local = threading.local()  # this thread's running job: its planner time so far

    # -- the planning budget -----------------------------------------------------------------------
    def planning_spent(self, task_id: str, *, exclude: str | None = None) -> tuple[float, int]:
        """Seconds the task's finished jobs (all but ``exclude``) spent on planner calls, and how many jobs did."""
        times = [
            float(j.summary.get(PLANNING_S_KEY, 0.0))
            for j in self.store.list_jobs(task_id)
            if j.id != exclude and j.summary.get(PLANNING_S_KEY)
        ]
        return sum(times), len(times)

    def _budget_error(self, job: Job, what: str, spent: float, jobs: int, *, late: bool) -> ErrorInfo:
        budget = self.planning_budget_s
        when = (
            f"the {what} answer of attempt {job.attempt} arrived after it ran out"
            if late
            else f"it was spent before the {what} call of attempt {job.attempt}"
        )
        return ErrorInfo(
            code=ErrorCode.timeout,
            message=f"the task's planning budget of {budget:g} s (GATEWAY_PLANNING_BUDGET_S) is spent: its planner "
            f"calls took {spent:.1f} s over {jobs} job(s), and {when}; the task fails rather than wait longer for "
            "the planner. Raise the budget or use a faster planner endpoint.",
        )

    def ask(self, job: Job, what: str, call: Callable[[Any], Any], request: Any) -> Any:
        """A planner call within the task's planning budget (:class:`PlanningBudgetError` when it is spent)."""
        budget = self.planning_budget_s
        before, jobs = self.planning_spent(job.task_id, exclude=job.id) if budget is not None else (0.0, 0)
        before += self._local.planning_s
        if budget is not None and before >= budget:
            raise PlanningBudgetError(self._budget_error(job, what, before, jobs, late=False))
        start = self.clock()
        try:
            answer = call(request)
        finally:
            elapsed = max(0.0, self.clock() - start)
            self._local.planning_s += elapsed
        usage = getattr(answer, "usage", None)
        if usage is not None:  # a VLM's tokens and images: summed into the job's summary (USAGE_KEY)
            spent = getattr(self._local, "usage", None) or {}
            self._local.usage = {k: spent.get(k, 0) + v for k, v in usage.model_dump().items()}
        if budget is not None and before + elapsed > budget:
            raise PlanningBudgetError(self._budget_error(job, what, before + elapsed, jobs + 1, late=True))
        return answer

    # -- records, observations, artefacts -----------------------------------------------------------
    def save_png(self, task_id: str, name: str, image: EncodedImage | None) -> str | None:
        """Write an image under ``artifact_dir/<task_id>/``; returns its file name (None if no image)."""
        if image is None:
            return None
        try:
            folder = self.artifact_dir / task_id
            folder.mkdir(parents=True, exist_ok=True)
            (folder / name).write_bytes(base64.b64decode(image.data))
        except (OSError, ValueError) as exc:
            log.warning("could not write artifact %s/%s: %s", task_id, name, exc)
            return None
        return name

    def jobs(self, task_id: str, kind: JobKind, attempt: int | None = None) -> list[Job]:
        """The task's jobs of one kind (of one attempt, if given), in creation order."""
        return [
            j for j in self.store.list_jobs(task_id) if j.kind is kind and (attempt is None or j.attempt == attempt)
        ]

    def plan_of(self, task_id: str, attempt: int) -> PlanSkeleton | None:
        """The plan of an attempt (also an invalid one, which the reflector may still read)."""
        for j in self.jobs(task_id, JobKind.plan, attempt):
            output = self.store.get_output(j.id)
            if output and output.get("plan"):
                return PlanSkeleton.model_validate(output["plan"])
        return None

    def require_plan(self, job: Job) -> PlanSkeleton:
        """The plan of the job's attempt; ``RuntimeError`` when none is stored."""
        plan = self.plan_of(job.task_id, job.attempt)
        if plan is None:
            raise RuntimeError(f"attempt {job.attempt} of task {job.task_id} has no stored plan")
        return plan

    def history(self, task_id: str, before_attempt: int) -> list[AttemptRecord]:
        """Reflected earlier attempts, oldest first."""
        records = []
        for j in self.jobs(task_id, JobKind.reflect):
            if j.attempt < before_attempt and j.status is Status.succeeded:
                output = self.store.get_output(j.id)
                if output and output.get("record"):
                    records.append(AttemptRecord.model_validate(output["record"]))
        return sorted(records, key=lambda r: r.attempt)[-16:]

    def state(self, task_id: str) -> EpisodeState:
        """The executor's object poses and grasp of the task's episode, without images (nothing rendered)."""
        return self.clients.executor.state(task_id)

    def observe(self, task_id: str, *, depth: bool = False) -> Observation:
        """The executor's current observation of the task's episode (with the depth image on request)."""
        return self.clients.executor.observation(task_id, depth=depth)
