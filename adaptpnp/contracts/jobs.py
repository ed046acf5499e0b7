"""Tasks, jobs and events: the gateway's public records."""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Annotated, Any, Literal

from pydantic import Field, field_validator

from adaptpnp.contracts.common import Contract, ErrorInfo, FiniteFloat
from adaptpnp.contracts.plan import ModelUsage
from adaptpnp.contracts.scene import SceneSpec


class Status(StrEnum):
    """Our own lifecycle states, for tasks and jobs alike (never Celery's)."""

    queued = "queued"
    running = "running"
    succeeded = "succeeded"
    failed = "failed"
    cancelled = "cancelled"

    @property
    def terminal(self) -> bool:
        """Whether nothing more will happen to a record in this state."""
        return self in (Status.succeeded, Status.failed, Status.cancelled)


class JobKind(StrEnum):
    """What a job does in the episode loop."""

    plan = "plan"
    sample = "sample"
    select = "select"
    execute = "execute"
    reflect = "reflect"


class BenchmarkScene(Contract):
    """A benchmark task's scene, reset with a seed."""

    benchmark: str = Field(description="Benchmark task name, see GET /v1/benchmarks.")
    seed: Annotated[int, Field(ge=0, le=2**31 - 1, strict=True)] = Field(
        default=0, description="Seed of the task's reset (an integer, not a string or boolean)."
    )


class CustomScene(Contract):
    """A user's own scene."""

    spec: SceneSpec = Field(
        description="The full scene specification. Plain boxes described with their body axes in another order "
        "than the benchmark's are relabelled (docs/scenes.md, 'Body axes'); a mesh standing on the table must be "
        "in one of its stable resting poses (docs/scenes.md, 'Meshes')."
    )

    @field_validator("spec")
    @classmethod
    def _canonical_axes(cls, spec: SceneSpec) -> SceneSpec:
        from adaptpnp.contracts.scene import check_mesh_rests, with_canonical_box_axes

        spec = with_canonical_box_axes(spec)
        check_mesh_rests(spec)
        return spec


class TaskOptions(Contract):
    """Knobs of one episode."""

    max_replans: Annotated[int, Field(ge=0, le=10, strict=True)] = Field(
        default=3, description="Replans allowed after the first plan."
    )
    n_candidates: Annotated[int, Field(ge=1, le=4096, strict=True)] = Field(
        default=64, description="Sub-goal candidates per step."
    )
    seed: Annotated[int, Field(ge=0, le=2**31 - 1, strict=True)] | None = Field(
        default=None, description="Seed of sampling and skills; default: the scene seed."
    )
    subgoals: Literal["pose", "keypoint"] = Field(
        default="pose",
        description="How a push, rotate or moveto step gets its sub-goal. 'pose' (the method): 6D object poses "
        "sampled and checked in the digital twin around the step's place, rendered, and one chosen by the planner. "
        "'keypoint' (the paper's 'w/o pose' ablation, Table IV): the planner grounds the place (the target too) to "
        "a 2D keypoint, the gateway back-projects it through the depth image to a 3D point and puts the object's "
        "centre at its resting height above it; the orientation is fixed: the current one for push and moveto, "
        "a 90-degree tip toward the keypoint for rotate. No twin sampling, no selection.",
    )
    record: bool = Field(
        default=False,
        description="When the task ends, also write a Rerun recording (task.rrd: the 3D scene over simulated time, "
        "camera images, candidate poses, the chosen sub-goals, trajectories; open it with `rerun task.rrd`) beside "
        "its images. Needs the gateway's optional extra rerun-sdk; without it the task runs and a warning is logged.",
    )


class TaskCreate(Contract):
    """Body of POST /v1/tasks."""

    instruction: str = Field(min_length=1, max_length=2000, description="Natural-language instruction.")
    scene: BenchmarkScene | CustomScene = Field(description="A benchmark name and seed, or a full scene spec.")
    options: TaskOptions = Field(default_factory=TaskOptions, description="Episode options.")


class TaskAccepted(Contract):
    """Answer to POST /v1/tasks."""

    task_id: str = Field(description="Id of the new (or, with a repeated Idempotency-Key, existing) task.")


class MovedObject(Contract):
    """A movable object other than the target that the episode moved (a side effect)."""

    name: str = Field(description="Name of the object.")
    distance_m: FiniteFloat = Field(description="Distance its centre moved from its start, metres.")
    rotation_deg: FiniteFloat = Field(description="Angle it turned from its start, degrees (symmetry-aware).")


class TaskResult(Contract):
    """How the episode ended against the target."""

    success: bool = Field(description="Whether the target condition was met.")
    position_error_m: FiniteFloat | None = Field(default=None, description="Final distance to the target pose, metres.")
    orientation_error_deg: FiniteFloat | None = Field(default=None, description="Final orientation error, degrees.")
    in_region: bool | None = Field(default=None, description="For region targets: whether the object is inside.")
    replans: int = Field(default=0, description="Replans used.")
    message: str = Field(default="", description="Summary for people.")
    moved_objects: list[MovedObject] = Field(
        default_factory=list,
        description="Every movable object other than the target whose final pose is more than 2 cm or 10 degrees "
        "from its start (side effects: shoved along, knocked over or off the table); tools used count too.",
    )
    usage: ModelUsage | None = Field(
        default=None,
        description="Model cost of the task's planner calls summed over its jobs (VLM backends; none for offline).",
    )


class Task(Contract):
    """A task record."""

    id: str = Field(description="Task id.")
    instruction: str = Field(description="The instruction.")
    scene_source: Literal["benchmark", "custom"] = Field(description="Where the scene came from.")
    benchmark: str | None = Field(default=None, description="Benchmark name, for benchmark scenes.")
    seed: int = Field(description="Seed of the episode.")
    options: TaskOptions = Field(description="Episode options.")
    status: Status = Field(description="Lifecycle state.")
    attempt: int = Field(default=0, description="Current attempt (0 is the first plan, n the n-th replan).")
    created_at: datetime = Field(description="When the task was accepted (UTC).")
    updated_at: datetime = Field(description="Last change (UTC).")
    result: TaskResult | None = Field(default=None, description="Outcome, once finished.")
    error: ErrorInfo | None = Field(default=None, description="Why the task could not run, if it errored.")
    owner: str | None = Field(
        default=None,
        description="Id of the API key that created the task (16 hex digits of its SHA-256, never the key); only "
        "that key can see the task. Null when the gateway runs without API keys.",
    )


class Job(Contract):
    """One unit of queued work of a task's episode loop."""

    id: str = Field(description="Job id (also the queue message id).")
    task_id: str = Field(description="The task it belongs to.")
    kind: JobKind = Field(description="What the job does.")
    attempt: int = Field(description="Attempt number: 0 for the first plan, n for the n-th replan.")
    step_index: int | None = Field(default=None, description="Plan step the job works on (sample, select, execute).")
    parent_id: str | None = Field(default=None, description="The job that enqueued this one.")
    status: Status = Field(description="Lifecycle state.")
    created_at: datetime = Field(description="When it was enqueued (UTC).")
    started_at: datetime | None = Field(default=None, description="When a worker started it (UTC).")
    finished_at: datetime | None = Field(default=None, description="When it finished (UTC).")
    runs: int = Field(default=0, description="How many times a worker started it (more than 1 after a redelivery).")
    error: ErrorInfo | None = Field(default=None, description="Why it failed.")
    summary: dict[str, Any] = Field(default_factory=dict, description="Short result, e.g. the plan or the chosen pose.")


class JobList(Contract):
    """Jobs of a task, in creation order."""

    jobs: list[Job] = Field(description="Jobs, oldest first.")


class Event(Contract):
    """A progress event of a task, as streamed over server-sent events."""

    id: str = Field(description="Event id (a Redis stream id; use as Last-Event-ID to resume).")
    task_id: str = Field(description="Task id.")
    type: str = Field(description="Event type, e.g. job.started, job.succeeded, task.succeeded.")
    time: datetime = Field(description="When it happened (UTC).")
    job_id: str | None = Field(default=None, description="Job it concerns, if any.")
    data: dict[str, Any] = Field(default_factory=dict, description="Event payload.")


class BenchmarkInfo(Contract):
    """A benchmark task the gateway can reset."""

    name: str = Field(description="Task name, as given in scene.benchmark.")
    kind: str = Field(description="Task family.")
    description: str = Field(description="What the task is.")
    instruction: str = Field(description="A default instruction for it.")


class BenchmarkList(Contract):
    """All benchmark tasks."""

    benchmarks: list[BenchmarkInfo] = Field(description="Registered tasks.")


class Health(Contract):
    """Liveness or readiness answer."""

    status: Literal["ok", "unavailable"] = Field(description="'ok' when healthy or ready.")
    checks: dict[str, str] = Field(default_factory=dict, description="Per-dependency result.")
    elapsed_s: FiniteFloat | None = Field(default=None, description="Time the checks took.")
