"""What the dashboard's pages show, read from the gateway's records (no web framework here).

The task list scans the task records (``<prefix>:task:<id>``), newest first, with filters; a task's view
is its record, its jobs with their summaries, each attempt's plan skeleton (from the plan job's output)
and the scene's target with its tolerances, so the page can put the final pose errors beside them.
Artefacts (observation and candidate images, replays) are files under ``<artifact_dir>/<task_id>/``.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from adaptpnp.contracts import Job, JobKind, Task
from services.gateway.store import Store

#: File names the artefact route serves (no path separators, a known suffix).
ARTIFACT_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,200}\.(png|gif|mp4|rrd|json)$")

#: Most task records one list scan reads.
SCAN_LIMIT = 5000


class ArtifactNotFoundError(LookupError):
    """No such artefact file (or a name the route does not serve)."""


def _owner_ok(task: Task, owner: str | None) -> bool:
    return owner is None or getattr(task, "owner", None) == owner


def task_row(task: Task) -> dict[str, Any]:
    """One line of the task list."""
    result = task.result
    return {
        "id": task.id,
        "instruction": task.instruction,
        "benchmark": task.benchmark,
        "scene_source": task.scene_source,
        "seed": task.seed,
        "status": task.status.value,
        "attempt": task.attempt,
        "created_at": task.created_at.isoformat(),
        "updated_at": task.updated_at.isoformat(),
        "success": None if result is None else result.success,
        "position_error_m": None if result is None else result.position_error_m,
        "orientation_error_deg": None if result is None else result.orientation_error_deg,
        "replans": None if result is None else result.replans,
        "error_code": None if task.error is None else task.error.code.value,
    }


def list_tasks(
    store: Store,
    *,
    status: str | None = None,
    benchmark: str | None = None,
    text: str | None = None,
    owner: str | None = None,
    limit: int = 100,
) -> list[dict[str, Any]]:
    """Task rows, newest first, filtered by status, benchmark, a substring of the instruction or id, and owner.

    ``owner`` (the caller's API key id when keys are on) keeps only that caller's tasks.
    """
    prefix = store.task_key("")
    keys = []
    for key in store.r.scan_iter(match=store.task_key("*"), count=500):
        name = key.decode() if isinstance(key, bytes) else str(key)
        if ":" not in name[len(prefix) :]:  # the record itself, not its :scene, :jobs, :events keys
            keys.append(name)
        if len(keys) >= SCAN_LIMIT:
            break
    tasks = []
    for raw in store.r.mget(keys) if keys else []:
        if raw is None:
            continue
        try:
            task = Task.model_validate_json(raw)
        except ValueError:
            continue
        if not _owner_ok(task, owner):
            continue
        if status and task.status.value != status:
            continue
        if benchmark and task.benchmark != benchmark:
            continue
        if text and text.lower() not in f"{task.id} {task.instruction}".lower():
            continue
        tasks.append(task)
    tasks.sort(key=lambda t: t.created_at, reverse=True)
    return [task_row(t) for t in tasks[:limit]]


def _job_view(job: Job) -> dict[str, Any]:
    return {
        "id": job.id,
        "kind": job.kind.value,
        "attempt": job.attempt,
        "step_index": job.step_index,
        "parent_id": job.parent_id,
        "status": job.status.value,
        "created_at": job.created_at.isoformat(),
        "started_at": None if job.started_at is None else job.started_at.isoformat(),
        "finished_at": None if job.finished_at is None else job.finished_at.isoformat(),
        "duration_s": None
        if job.started_at is None or job.finished_at is None
        else round((job.finished_at - job.started_at).total_seconds(), 3),
        "runs": job.runs,
        "error": None if job.error is None else job.error.model_dump(mode="json"),
        "summary": job.summary,
    }


def task_view(store: Store, task: Task, artifact_dir: str | Path) -> dict[str, Any]:
    """Everything the task page shows: the record, the target and tolerances, jobs, plans, artefacts."""
    jobs = store.list_jobs(task.id)
    plans: dict[int, Any] = {}
    for job in jobs:
        if job.kind is JobKind.plan:
            output = store.get_output(job.id) or {}
            if output.get("plan"):
                plans[job.attempt] = output["plan"]
    scene = store.get_scene(task.id)
    folder = Path(artifact_dir) / task.id
    files = sorted(p.name for p in folder.iterdir() if ARTIFACT_NAME.match(p.name)) if folder.is_dir() else []
    return {
        "task": task.model_dump(mode="json"),
        "target": None if scene is None else scene.target.model_dump(mode="json"),
        "objects": [] if scene is None else [o.name for o in scene.objects],
        "jobs": [_job_view(j) for j in jobs],
        "plans": {str(k): v for k, v in sorted(plans.items())},
        "artifacts": files,
        "has_motion": any(j.kind is JobKind.execute and j.status.terminal for j in jobs),
    }


def artifact_path(artifact_dir: str | Path, task_id: str, name: str) -> Path:
    """The file of artefact ``name`` of a task; :class:`ArtifactNotFoundError` when absent or not servable."""
    if not ARTIFACT_NAME.match(name):
        raise ArtifactNotFoundError(f"{name!r} is not an artefact name (letters, digits, '_.-', a known suffix)")
    path = Path(artifact_dir) / task_id / name
    if not path.is_file():
        raise ArtifactNotFoundError(f"task {task_id} has no artefact {name!r}")
    return path


def motion_of(store: Store, task_id: str) -> list[dict[str, Any]]:
    """The recorded motion of each executed step, in order: ``{"attempt", "step_index", "label", "motion"}``.

    The executor returns each step's recording in its feedback (``ExecutionFeedback.motion``), which the execute
    job keeps in its output; steps without a recording (recording off, an older executor) are left out.
    """
    out = []
    for job in store.list_jobs(task_id):
        if job.kind is not JobKind.execute or not job.status.terminal:
            continue
        feedback = (store.get_output(job.id) or {}).get("feedback") or {}
        motion = feedback.get("motion")
        if motion and motion.get("frames"):
            out.append(
                {
                    "attempt": job.attempt,
                    "step_index": job.step_index,
                    "label": job.summary.get("step", ""),
                    "motion": motion,
                }
            )
    return out
