"""The episode loop as a chain of queued jobs (domain code: no FastAPI, no Celery).

One attempt ``a`` of a task runs these jobs, each created and enqueued by the one before::

    plan(a) -> [sample(a, i) -> select(a, i)] -> execute(a, i) -> ... -> (task succeeded)
                                  any failure -> reflect(a) -> plan(a + 1)  (while replans are left)

* ``plan``: on attempt 0 first creates the executor episode (id = task id); observes; asks the
  planner for a plan skeleton with the earlier attempts as history; checks the plan names only
  objects of the scene (an invalid plan is a reflectable failure).
* ``sample`` (push, rotate, moveto): observes the current poses and asks the twin for sub-goal
  candidates around the anchor: the target pose when ``params["place"] == "target"`` (its
  position and yaw); for any other place word the planner grounds it (``POST /v1/ground``:
  region reasoning, then a pixel of the observation image) and the pixel is back-projected
  through the observation's depth image and camera to the world anchor (the observation is then
  fetched with depth); a step with no place samples around the object's current position. A
  grounding pixel outside the image fails the job ``invalid_request``, one on the background (no
  depth) ``no_feasible_subgoal``; a place the planner cannot ground (422, e.g. an unknown word)
  ``invalid_plan``. The seed derives from the task seed, attempt and step, so a rerun samples
  the same candidates.
* ``select``: shows the rendered candidates to the planner's selector; the choice is the sub-goal.
* With the task option ``subgoals="keypoint"`` (the paper's 'w/o pose' ablation) the ``sample`` job
  samples nothing: the planner grounds the step's place (the target too) to a pixel, the pixel is
  back-projected through the depth image, and the sub-goal is the object at its resting height above
  that point with a fixed orientation (:func:`keypoint_subgoal`); ``execute`` follows, no ``select``.
* ``execute``: the executor runs the step with ``step_id`` = the job id (the executor dedupes by
  it). Grasp and release skip sampling: grasp's sub-goal is the object's current pose, release
  has none. After the last step the task is evaluated against the scene target (symmetry-aware
  for poses, containment for regions); a miss is a failure of the last step (``target_not_met``).
* ``reflect``: when a replan follows and the attempt's executed steps may have left something in the
  hand (a grasp or a tool push without a release after it), first sends the executor a ``release``
  (open, withdraw, lift; ``step_id`` = the reflect job id + ``-release``) so the replan starts with
  a free hand; then asks the reflector why the attempt failed; then replans or ends the task failed.

Successor ids are deterministic (uuid5 of parent id, kind, attempt and step) and the store
creates them at most once, so a redelivered job never duplicates a job or a replan. A job whose
record is terminal is never run again (an executed step is never re-sent); a job found
``running`` is a redelivery after a lost worker and runs again (its downstream calls are
idempotent: same seed, same ``step_id``).

Planning budget: every planner call of a task (plan, reflect, select, ground) is timed, and each job records its
planner time in its summary (``planning_s``). A task's planner calls share one budget (``planning_budget_s``, the
gateway setting ``GATEWAY_PLANNING_BUDGET_S``; the planner's own ``PLANNER_BUDGET_S`` bounds a single call): a call
that starts with the budget spent, or whose answer arrives after it ran out, ends the task ``failed`` with error code
``timeout`` and a message saying the planning budget is spent, how much and over how many calls; no reflection
follows (a reflection would be one more planner call).

Errors from downstream services fail the job with their ``ErrorInfo``. Failures the reflector
can reason about (execution errors, no feasible sub-goal, an invalid plan, a missed target) lead
to a ``reflect`` job; infrastructure and planner errors end the task ``failed`` with that error.
"""

from __future__ import annotations

import base64
import logging
import math
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from adaptpnp.camera import decode_depth, decode_png, deproject, encode_png, pixel_to_world
from adaptpnp.contracts import (
    AttemptRecord,
    Candidate,
    CandidateView,
    EncodedImage,
    EpisodeCreate,
    ErrorCode,
    ErrorInfo,
    ExecutionFeedback,
    InvalidPlanError,
    Job,
    JobKind,
    Observation,
    PlanRequest,
    PlanSkeleton,
    PlanStep,
    Pose,
    Primitive,
    ReflectRequest,
    SampleRequest,
    SceneDescription,
    SceneSpec,
    SelectRequest,
    Status,
    StepRequest,
    Task,
    TaskResult,
    check_plan,
)
from adaptpnp.contracts.grounding import GroundRequest, GroundResponse
from adaptpnp.contracts.plan import NEEDS_SUBGOAL
from adaptpnp.contracts.scene import CameraSpec, ObjectSpec, orientation_error_deg, position_error_m
from adaptpnp.errors import REFLECTABLE
from adaptpnp.geometry import box_corners, quat_from_axis_angle, quat_multiply, quat_to_matrix, yaw_of
from services.common.clients import Clients, ServiceCallError
from services.gateway.queue import JobQueue
from services.gateway.store import Store, TaskUpdate, utcnow

log = logging.getLogger("adaptpnp.gateway.loop")

#: Namespace of the deterministic job ids.
JOB_NAMESPACE = uuid.UUID("5d6b1d2e-7f0a-4c1e-9a51-3b1f0c2d9e47")


#: The place word the gateway resolves itself, to the scene's target pose or region; others are grounded.
TARGET_PLACE = "target"

#: Longest free text (reasoning) copied into a job summary.
SUMMARY_TEXT_CHARS = 600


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


def held_in_hand(step: PlanStep, obs: Observation) -> Pose | None:
    """The grasp transform of the object a moveto carries, as the executor's observation reports it (the twin checks
    the hand pose that places it at each candidate); None for other steps or when it is not what the hand holds."""
    held = obs.held
    if step.primitive is not Primitive.moveto or held is None or held.object != step.object:
        return None
    return held.in_hand


def derive_seed(task_seed: int, attempt: int, step_index: int) -> int:
    """Seed of one step's sampling: a fixed function of the task seed, attempt and step."""
    return (task_seed * 1_000_003 + attempt * 10_007 + (step_index + 1) * 101) % (2**31 - 1)


class PlanningBudgetError(Exception):
    """The task's planner calls have spent its planning budget; ``error`` is the task's failure."""

    def __init__(self, error: ErrorInfo) -> None:
        super().__init__(error.message)
        self.error = error


#: Job-summary key of the seconds a job spent waiting on planner calls.
PLANNING_S_KEY = "planning_s"


class GroundingError(Exception):
    """A step's place could not be grounded to a world anchor; ``error`` says why, ``summary`` what was tried."""

    def __init__(self, error: ErrorInfo, summary: dict[str, Any]) -> None:
        super().__init__(error.message)
        self.error = error
        self.summary = summary


def needs_grounding(step: PlanStep) -> bool:
    """Whether the step's sub-goal anchor comes from grounding: a sampled step with a place other than the target."""
    place = step.params.get("place")
    return step.primitive in NEEDS_SUBGOAL and place is not None and place != TARGET_PLACE


#: Neighbouring depths further apart than this (metres) are a discontinuity: no interpolation across it.
DEPTH_EDGE_M = 0.01


def interpolated_depth(depth: np.ndarray, u: float, v: float, far: float) -> float | None:
    """Bilinear depth at a fractional pixel, or None where a neighbour is background or across a depth edge."""
    h, w = depth.shape
    u0, v0 = min(max(math.floor(u), 0), w - 1), min(max(math.floor(v), 0), h - 1)
    u1, v1 = min(u0 + 1, w - 1), min(v0 + 1, h - 1)
    quad = np.array([[depth[v0, u0], depth[v0, u1]], [depth[v1, u0], depth[v1, u1]]], dtype=float)
    if not np.all(np.isfinite(quad)) or quad.max() >= far * 0.999 or quad.max() - quad.min() > DEPTH_EDGE_M:
        return None
    fu, fv = min(max(u - u0, 0.0), 1.0), min(max(v - v0, 0.0), 1.0)
    top = quad[0, 0] * (1 - fu) + quad[0, 1] * fu
    bottom = quad[1, 0] * (1 - fu) + quad[1, 1] * fu
    return float(top * (1 - fv) + bottom * fv)


def back_project(observation: Observation, pixel: tuple[float, float]) -> np.ndarray:
    """World point (metres) of an image pixel (u, v) through the observation's depth image and camera.

    ``adaptpnp.camera.pixel_to_world`` checks the pixel and reads the nearest pixel's depth; where the four
    neighbouring depths lie on one surface the depth is interpolated bilinearly instead (seen obliquely, a
    surface's depth changes by millimetres across half a pixel). ``ValueError`` when the observation has no
    depth image, the pixel is outside the image, or it has no depth (the background).
    """
    if observation.depth is None:
        raise ValueError("the observation has no depth image; fetch it with depth=true to back-project a pixel")
    k = observation.camera.intrinsics
    depth = decode_depth(observation.depth)
    if depth.shape != (k.height, k.width):
        raise ValueError(
            f"the depth image is {depth.shape[1]}x{depth.shape[0]} but the camera's is {k.width}x{k.height}"
        )
    camera = CameraSpec(intrinsics=k, extrinsics=observation.camera.extrinsics)
    u, v = float(pixel[0]), float(pixel[1])
    point = pixel_to_world(u, v, depth, camera)
    d = interpolated_depth(depth, u, v, k.far)
    return point if d is None else deproject(u, v, d, camera)


def mark_pixel(image: EncodedImage, pixel: tuple[float, float], radius: int = 6) -> EncodedImage:
    """The image with a crosshair at ``pixel`` (the grounding artefact)."""
    rgb = np.array(decode_png(image))
    h, w = rgb.shape[:2]
    u, v = round(pixel[0]), round(pixel[1])
    color = np.array([255, 0, 255], dtype=np.uint8)
    rgb[max(0, v - 1) : v + 2, max(0, u - radius) : u + radius + 1] = color
    rgb[max(0, v - radius) : v + radius + 1, max(0, u - 1) : u + 2] = color
    return encode_png(rgb[:h, :w])


#: Below this horizontal distance (metres) from the object, a keypoint gives no direction to tip toward.
KEYPOINT_MIN_DIRECTION_M = 0.005


def keypoint_subgoal(obj: ObjectSpec, current: Pose, point: tuple[float, float, float], primitive: Primitive) -> Pose:
    """A sub-goal from a 3D keypoint with a fixed orientation (the paper's 'w/o pose' ablation).

    Orientation: for ``rotate`` a fixed 90-degree tip of the current orientation toward the keypoint, over the
    support edge that faces it (the horizontal body axis nearest the direction from the object's centre to the
    keypoint; world +x when they coincide), so it lands on a neighbouring face; for
    ``push`` and ``moveto`` the current orientation (a 2D keypoint carries no rotation). Position: the keypoint's
    x, y, and its z plus the object's resting height in that orientation (centre above its lowest point).
    """
    orientation = tuple(current.orientation)
    if primitive is Primitive.rotate:
        dx, dy = point[0] - current.position[0], point[1] - current.position[1]
        norm = math.hypot(dx, dy)
        want = np.array([dx / norm, dy / norm]) if norm > KEYPOINT_MIN_DIRECTION_M else np.array([1.0, 0.0])
        # tip over the support edge facing the keypoint: the horizontal body axis (either sign) nearest its direction
        m = quat_to_matrix(orientation)
        axes = [sign * m[:2, a] / np.linalg.norm(m[:2, a]) for a in range(3) if abs(m[2, a]) < 0.5 for sign in (1, -1)]
        ux, uy = max(axes, key=lambda u: float(u @ want)) if axes else want
        tip = quat_from_axis_angle((-float(uy), float(ux), 0.0), math.pi / 2)  # z x u: the top moves along u
        orientation = quat_multiply(tip, orientation)
    offset = -float(box_corners((0.0, 0.0, 0.0), orientation, obj.size)[:, 2].min())
    return Pose(position=(float(point[0]), float(point[1]), float(point[2]) + offset), orientation=orientation)


@dataclass
class Evaluation:
    """The final object pose against the scene target."""

    success: bool
    position_error_m: float | None = None
    orientation_error_deg: float | None = None
    in_region: bool | None = None
    message: str = ""

    def result(self, *, success: bool, replans: int, message: str) -> TaskResult:
        """The task result carrying this evaluation's errors."""
        return TaskResult(
            success=success,
            position_error_m=self.position_error_m,
            orientation_error_deg=self.orientation_error_deg,
            in_region=self.in_region,
            replans=replans,
            message=message,
        )


def evaluate_target(scene: SceneSpec, poses: dict[str, Pose]) -> Evaluation:
    """Whether the target object meets the scene target (pose within tolerances, or inside the region)."""
    target = scene.target
    pose = poses.get(target.object)
    if pose is None:
        return Evaluation(False, message=f"no pose of target object {target.object!r} was observed")
    if target.region is not None:
        inside = target.region.contains(pose.position)
        where = "inside" if inside else "outside"
        return Evaluation(inside, in_region=inside, message=f"{target.object} is {where} the target region")
    assert target.pose is not None
    spec = scene.object(target.object)
    pe = position_error_m(pose.position, target.pose.position)
    oe = orientation_error_deg(spec, pose.orientation, target.pose.orientation)
    tol = target.tolerances
    ok = pe <= tol.position_m and oe <= tol.orientation_deg
    message = (
        f"{target.object} is {100 * pe:.1f} cm and {oe:.1f} deg from the target "
        f"(tolerance {100 * tol.position_m:.1f} cm, {tol.orientation_deg:.1f} deg)"
    )
    return Evaluation(ok, pe, oe, message=message)


@dataclass
class Outcome:
    """What a job handler decided; the runner commits it in one store transaction."""

    status: Status
    summary: dict[str, Any] = field(default_factory=dict)
    error: ErrorInfo | None = None
    output: dict[str, Any] | None = None
    successors: list[Job] = field(default_factory=list)
    task_update: TaskUpdate | None = None
    progress: list[str] = field(default_factory=list)


def _short(text: str, limit: int = SUMMARY_TEXT_CHARS) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _pose_brief(pose: Pose) -> dict[str, Any]:
    return {
        "position": [round(v, 4) for v in pose.position],
        "yaw_deg": round(math.degrees(yaw_of(pose.orientation)), 2),
    }


class JobRunner:
    """Runs one episode job by id: loads its records, calls the services, commits the outcome.

    ``store`` holds the records, ``queue`` receives the successors, ``clients`` are the planner,
    twin and executor clients (``services.common.clients.Clients`` or objects with the same methods),
    ``artifact_dir`` is where images are written (``<artifact_dir>/<task_id>/<name>.png``).
    ``planning_budget_s`` is the wall time all planner calls of one task may take together (None: unbounded),
    measured with ``clock`` (seconds, monotonic).
    """

    def __init__(
        self,
        store: Store,
        queue: JobQueue,
        clients: Clients,
        artifact_dir: str | Path,
        *,
        cleanup_episodes: bool = True,
        planning_budget_s: float | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.store = store
        self.queue = queue
        self.clients = clients
        self.artifact_dir = Path(artifact_dir)
        self.cleanup_episodes = cleanup_episodes
        self.planning_budget_s = planning_budget_s
        self.clock = clock
        self._local = threading.local()  # this thread's running job: its planner time so far

    # -- entry point ----------------------------------------------------------------------------
    def run(self, job_id: str) -> Job | None:
        """Run the job ``job_id`` (at-least-once safe); returns its record afterwards, None if unknown."""
        job = self.store.get_job(job_id)
        if job is None:
            log.warning("job %s is unknown; dropping it", job_id)
            return None
        if job.status.terminal:
            # Already done: a redelivery. Make sure its successors were enqueued (a crash may have
            # happened between the commit and the enqueue), run nothing.
            for succ in self.store.successors(job_id):
                if succ.status is Status.queued:
                    self.queue.enqueue(succ.id)
            return job
        started = self.store.start_job(job_id)
        if started is None:
            return self.store.get_job(job_id)
        task = self.store.require_task(started.task_id)
        scene = self.store.get_scene(started.task_id)
        self._local.planning_s = 0.0
        try:
            if scene is None:
                raise RuntimeError(f"task {task.id} has no scene record")
            outcome = self._dispatch(started, task, scene)
        except PlanningBudgetError as exc:
            log.info("job %s (%s): %s", job_id, started.kind.value, exc)
            outcome = self._end_task(started, task, exc.error, Outcome(Status.failed, error=exc.error))
        except ServiceCallError as exc:
            log.info("job %s (%s) failed: %s", job_id, started.kind.value, exc)
            outcome = self._failure(started, task, exc.error, summary={"service": exc.service, "status": exc.status})
        except Exception as exc:
            log.exception("job %s (%s) crashed", job_id, started.kind.value)
            error = ErrorInfo(
                code=ErrorCode.internal_error,
                message=f"the gateway's {started.kind.value} job crashed: {type(exc).__name__}: {exc}",
            )
            outcome = self._end_task(started, task, error, Outcome(Status.failed, error=error))
        if self._local.planning_s > 0.0:
            outcome.summary[PLANNING_S_KEY] = round(self._local.planning_s, 4)
        result = self.store.finish_job(
            job_id,
            status=outcome.status,
            summary=outcome.summary,
            error=outcome.error,
            output=outcome.output,
            successors=outcome.successors,
            task_update=outcome.task_update,
            progress=outcome.progress,
        )
        for succ_id in result.enqueue:
            self.queue.enqueue(succ_id)
        if result.applied and result.task is not None and result.task.status.terminal:
            self._cleanup(result.task)
        return result.job

    def _dispatch(self, job: Job, task: Task, scene: SceneSpec) -> Outcome:
        handlers = {
            JobKind.plan: self._plan,
            JobKind.sample: self._sample,
            JobKind.select: self._select,
            JobKind.execute: self._execute,
            JobKind.reflect: self._reflect,
        }
        return handlers[job.kind](job, task, scene)

    def _cleanup(self, task: Task) -> None:
        if not self.cleanup_episodes:
            return
        try:
            self.clients.executor.delete_episode(task.id)
        except ServiceCallError as exc:
            log.info("could not delete executor episode %s: %s", task.id, exc)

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

    def _ask(self, job: Job, what: str, call: Callable[[Any], Any], request: Any) -> Any:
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
        if budget is not None and before + elapsed > budget:
            raise PlanningBudgetError(self._budget_error(job, what, before + elapsed, jobs + 1, late=True))
        return answer

    # -- shared helpers -------------------------------------------------------------------------
    def _save_png(self, task_id: str, name: str, image: EncodedImage | None) -> str | None:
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

    def _jobs(self, task_id: str, kind: JobKind, attempt: int | None = None) -> list[Job]:
        return [
            j for j in self.store.list_jobs(task_id) if j.kind is kind and (attempt is None or j.attempt == attempt)
        ]

    def _plan_of(self, task_id: str, attempt: int) -> PlanSkeleton | None:
        """The plan of an attempt (also an invalid one, which the reflector may still read)."""
        for j in self._jobs(task_id, JobKind.plan, attempt):
            output = self.store.get_output(j.id)
            if output and output.get("plan"):
                return PlanSkeleton.model_validate(output["plan"])
        return None

    def _require_plan(self, job: Job) -> PlanSkeleton:
        plan = self._plan_of(job.task_id, job.attempt)
        if plan is None:
            raise RuntimeError(f"attempt {job.attempt} of task {job.task_id} has no stored plan")
        return plan

    def _history(self, task_id: str, before_attempt: int) -> list[AttemptRecord]:
        """Reflected earlier attempts, oldest first."""
        records = []
        for j in self._jobs(task_id, JobKind.reflect):
            if j.attempt < before_attempt and j.status is Status.succeeded:
                output = self.store.get_output(j.id)
                if output and output.get("record"):
                    records.append(AttemptRecord.model_validate(output["record"]))
        return sorted(records, key=lambda r: r.attempt)[-16:]

    def _step_job(self, parent: Job, plan: PlanSkeleton, index: int) -> Job:
        kind = JobKind.sample if plan.steps[index].primitive in NEEDS_SUBGOAL else JobKind.execute
        return new_job(parent.task_id, kind, parent.attempt, step_index=index, parent_id=parent.id)

    def _observe(self, task_id: str, *, depth: bool = False) -> Observation:
        return self.clients.executor.observation(task_id, depth=depth)

    def _failure(
        self,
        job: Job,
        task: Task,
        error: ErrorInfo,
        *,
        summary: dict[str, Any] | None = None,
        output: dict[str, Any] | None = None,
        progress: list[str] | None = None,
    ) -> Outcome:
        """Fail ``job``: reflect on it when the reflector can help and a plan exists, else end the task."""
        outcome = Outcome(
            Status.failed, summary=summary or {}, error=error, output=output, progress=list(progress or [])
        )
        reflectable = (
            job.kind is not JobKind.reflect
            and error.code in REFLECTABLE
            and (self._plan_of(job.task_id, job.attempt) is not None or (output or {}).get("plan"))
        )
        if reflectable:
            where = f"step {job.step_index}" if job.step_index is not None else "planning"
            outcome.progress.append(f"attempt {job.attempt}: {where} failed ({error.code.value}): {error.message}")
            outcome.successors.append(new_job(task.id, JobKind.reflect, job.attempt, parent_id=job.id))
            return outcome
        return self._end_task(job, task, error, outcome)

    def _end_task(self, job: Job, task: Task, error: ErrorInfo, outcome: Outcome) -> Outcome:
        message = f"task failed in attempt {job.attempt} ({job.kind.value} job): {error.code.value}: {error.message}"
        outcome.task_update = TaskUpdate(
            status=Status.failed,
            error=error,
            result=TaskResult(success=False, replans=job.attempt, message=message),
            message=message,
        )
        return outcome

    # -- job kinds --------------------------------------------------------------------------------
    def _plan(self, job: Job, task: Task, scene: SceneSpec) -> Outcome:
        executor = self.clients.executor
        if job.attempt == 0:
            executor.create_episode(EpisodeCreate(episode_id=task.id, scene=scene, seed=task.seed))
        obs = self._observe(task.id)
        image = self._save_png(task.id, f"attempt{job.attempt}-plan-observation.png", obs.rgb)
        history = self._history(task.id, job.attempt)
        response = self._ask(
            job,
            "plan",
            self.clients.planner.plan,
            PlanRequest(
                instruction=task.instruction,
                observation=obs,
                history=history,
                seed=derive_seed(task.seed, job.attempt, -1),
            ),
        )
        plan = response.plan
        labels = [s.label() for s in plan.steps]
        summary: dict[str, Any] = {
            "plan": labels,
            "backend": response.backend,
            "model": response.model,
            "reasoning": _short(plan.reasoning),
            "observation": image,
            "history": len(history),
        }
        output = {"plan": plan.model_dump(mode="json"), "backend": response.backend, "model": response.model}
        try:
            check_plan(plan, [o.name for o in scene.objects])
        except InvalidPlanError as exc:
            error = ErrorInfo(code=ErrorCode.invalid_plan, message=f"the planner's plan is invalid: {exc}")
            return self._failure(job, task, error, summary=summary, output=output)
        return Outcome(
            Status.succeeded,
            summary=summary,
            output=output,
            successors=[self._step_job(job, plan, 0)],
            progress=[f"attempt {job.attempt}: plan {' -> '.join(labels)} ({response.backend})"],
        )

    def _anchor(
        self, job: Job, task: Task, scene: SceneSpec, step: PlanStep, obs: Observation, prefix: str
    ) -> tuple[tuple[float, float, float], float | None, dict[str, Any] | None]:
        """The world anchor (and heading) to sample around, and a summary of the grounding when there was one.

        ``place == "target"``: the target pose (or region centre). Another place: grounded by the planner to a
        pixel, back-projected through the depth image (:func:`back_project`); :class:`GroundingError` when that
        cannot be done. No place: the object's current position.
        """
        target = scene.target
        if step.params.get("place") == TARGET_PLACE:
            if target.pose is not None:
                return tuple(target.pose.position), yaw_of(target.pose.orientation), None  # type: ignore[return-value]
            assert target.region is not None
            return tuple(target.region.center), None, None  # type: ignore[return-value]
        if needs_grounding(step):
            anchor, grounding = self._ground(job, task, step, obs, prefix)
            return anchor, None, grounding
        name = step.object or target.object
        pose = obs.object_poses.get(name)
        if pose is None:
            raise RuntimeError(f"the observation has no pose of {name!r}; observed: {sorted(obs.object_poses)}")
        return tuple(pose.position), None, None  # type: ignore[return-value]

    def _ground(
        self, job: Job, task: Task, step: PlanStep, obs: Observation, prefix: str
    ) -> tuple[tuple[float, float, float], dict[str, Any]]:
        place = step.params.get("place")
        summary: dict[str, Any] = {"place": place}
        try:
            request = GroundRequest(
                instruction=task.instruction, step=step, observation=obs.model_copy(update={"depth": None})
            )
            answer: GroundResponse = self._ask(job, "ground", self.clients.planner.ground, request)
        except ServiceCallError as exc:
            if exc.status != 422:
                raise
            error = ErrorInfo(
                code=ErrorCode.invalid_plan,
                message=f"the planner cannot ground place {place!r} of {step.label()}: {exc.error.message}",
            )
            raise GroundingError(error, summary) from exc
        u, v = answer.pixel
        summary.update(
            region=_short(answer.region),
            pixel=[round(u, 2), round(v, 2)],
            backend=answer.backend,
            model=answer.model,
            backend_anchor=None if answer.anchor is None else [round(c, 4) for c in answer.anchor],
            reasoning=_short(answer.reasoning),
            image=self._save_png(task.id, f"{prefix}-grounding.png", mark_pixel(obs.rgb, (u, v))),
        )
        k = obs.camera.intrinsics
        if not (0 <= u <= k.width - 1 and 0 <= v <= k.height - 1):
            error = ErrorInfo(
                code=ErrorCode.invalid_request,
                message=f"the planner grounded place {place!r} of {step.label()} ({answer.region}) to pixel "
                f"({u:.1f}, {v:.1f}), outside the {k.width}x{k.height} observation image",
            )
            raise GroundingError(error, summary)
        try:
            point = back_project(obs, (u, v))
        except ValueError as exc:
            error = ErrorInfo(
                code=ErrorCode.no_feasible_subgoal,
                message=f"cannot back-project place {place!r} of {step.label()} ({answer.region}): {exc}",
            )
            raise GroundingError(error, summary) from exc
        anchor = (float(point[0]), float(point[1]), float(point[2]))
        summary["anchor"] = [round(c, 4) for c in anchor]
        return anchor, summary

    def _sample(self, job: Job, task: Task, scene: SceneSpec) -> Outcome:
        if task.options.subgoals == "keypoint":
            return self._keypoint(job, task, scene)
        plan = self._require_plan(job)
        index = job.step_index or 0
        step = plan.steps[index]
        obs = self._observe(task.id, depth=needs_grounding(step))
        prefix = f"attempt{job.attempt}-step{index}"
        try:
            anchor, anchor_yaw, grounding = self._anchor(job, task, scene, step, obs, prefix)
        except GroundingError as exc:
            return self._failure(job, task, exc.error, summary={"step": step.label(), "grounding": exc.summary})
        seed = derive_seed(task.seed, job.attempt, index)
        result = self.clients.twin.sample(
            SampleRequest(
                scene=scene,
                object_poses=obs.object_poses,
                step=step,
                next_step=plan.steps[index + 1] if index + 1 < len(plan.steps) else None,
                anchor=anchor,
                anchor_yaw=anchor_yaw,
                anchor_pose=target_pose_of(scene, step),
                held_in_hand=held_in_hand(step, obs),
                n_candidates=task.options.n_candidates,
                seed=seed,
            )
        )
        views = []
        for c in result.candidates:
            views.append(
                {
                    "index": c.index,
                    "score": round(c.score, 4),
                    "pose": _pose_brief(c.pose),
                    "image": self._save_png(task.id, f"{prefix}-candidate{c.index}.png", c.image),
                }
            )
        summary: dict[str, Any] = {
            "step": step.label(),
            "seed": seed,
            "anchor": [round(v, 4) for v in anchor],
            "anchor_yaw_deg": None if anchor_yaw is None else round(math.degrees(anchor_yaw), 2),
            **({"grounding": grounding} if grounding is not None else {}),
            "n_sampled": result.n_sampled,
            "n_feasible": result.n_feasible,
            "rejected": result.rejected,
            "candidates": views,
        }
        if not result.candidates:
            rejected = ", ".join(f"{k}: {v}" for k, v in sorted(result.rejected.items())) or "none recorded"
            error = ErrorInfo(
                code=ErrorCode.no_feasible_subgoal,
                message=f"no feasible sub-goal for step {index} ({step.label()}): {result.n_sampled} candidates "
                f"sampled around {summary['anchor']}, all rejected ({rejected})",
            )
            return self._failure(job, task, error, summary=summary)
        output = {
            "candidates": [c.model_dump(mode="json") for c in result.candidates],
            "description": obs.description.model_dump(mode="json"),
        }
        return Outcome(
            Status.succeeded,
            summary=summary,
            output=output,
            successors=[new_job(task.id, JobKind.select, job.attempt, step_index=index, parent_id=job.id)],
            progress=[
                f"attempt {job.attempt} step {index}: {result.n_feasible} of {result.n_sampled} sampled sub-goals "
                f"feasible, {len(result.candidates)} rendered"
            ],
        )

    def _keypoint(self, job: Job, task: Task, scene: SceneSpec) -> Outcome:
        """The 'w/o pose' ablation's sub-goal (``subgoals="keypoint"``): a grounded 2D keypoint plus depth.

        The planner grounds the step's place (``"target"`` too) to a pixel; it is back-projected through the depth
        image to a world point, and the sub-goal puts the object's centre at its resting height above that point
        (:func:`keypoint_subgoal`). No twin sampling and no selection: the execute job follows directly.
        """
        plan = self._require_plan(job)
        index = job.step_index or 0
        step = plan.steps[index]
        has_place = step.params.get("place") is not None
        obs = self._observe(task.id, depth=has_place)
        prefix = f"attempt{job.attempt}-step{index}"
        name = step.object or scene.target.object
        current = obs.object_poses.get(name)
        if current is None:
            raise RuntimeError(f"the observation has no pose of {name!r}; observed: {sorted(obs.object_poses)}")
        grounding: dict[str, Any] | None = None
        if has_place:
            try:
                point, grounding = self._ground(job, task, step, obs, prefix)
            except GroundingError as exc:
                return self._failure(job, task, exc.error, summary={"step": step.label(), "grounding": exc.summary})
        else:
            point = tuple(current.position)  # type: ignore[assignment]
        pose = keypoint_subgoal(scene.object(name), current, point, step.primitive)
        summary: dict[str, Any] = {
            "step": step.label(),
            "subgoals": "keypoint",
            "keypoint": [round(c, 4) for c in point],
            **({"grounding": grounding} if grounding is not None else {}),
            "pose": _pose_brief(pose),
        }
        return Outcome(
            Status.succeeded,
            summary=summary,
            output={"pose": pose.model_dump(mode="json")},
            successors=[new_job(task.id, JobKind.execute, job.attempt, step_index=index, parent_id=job.id)],
            progress=[
                f"attempt {job.attempt} step {index}: keypoint sub-goal at {summary['keypoint']} (no pose sampling)"
            ],
        )

    def _select(self, job: Job, task: Task, scene: SceneSpec) -> Outcome:
        plan = self._require_plan(job)
        index = job.step_index or 0
        step = plan.steps[index]
        sampled = self.store.get_output(job.parent_id or "")
        if not sampled:
            raise RuntimeError(f"select job {job.id} finds no candidates from its sample job {job.parent_id}")
        candidates = [Candidate.model_validate(c) for c in sampled["candidates"]]
        description = SceneDescription.model_validate(sampled["description"])
        response = self._ask(
            job,
            "select",
            self.clients.planner.select,
            SelectRequest(
                instruction=task.instruction,
                step=step,
                next_step=plan.steps[index + 1] if index + 1 < len(plan.steps) else None,
                candidates=[CandidateView(index=c.index, pose=c.pose, image=c.image) for c in candidates][:16],
                description=description,
            ),
        )
        chosen = next((c for c in candidates if c.index == response.index), None)
        if chosen is None:
            error = ErrorInfo(
                code=ErrorCode.planner_error,
                message=f"the selector chose candidate {response.index}, but only "
                f"{[c.index for c in candidates]} were offered",
            )
            return self._failure(job, task, error, summary={"index": response.index, "backend": response.backend})
        summary = {
            "step": step.label(),
            "index": chosen.index,
            "pose": _pose_brief(chosen.pose),
            "score": round(chosen.score, 4),
            "reasoning": _short(response.reasoning),
            "backend": response.backend,
        }
        return Outcome(
            Status.succeeded,
            summary=summary,
            output={"index": chosen.index, "pose": chosen.pose.model_dump(mode="json")},
            successors=[new_job(task.id, JobKind.execute, job.attempt, step_index=index, parent_id=job.id)],
            progress=[f"attempt {job.attempt} step {index}: chose sub-goal {chosen.index}"],
        )

    def _subgoal(self, job: Job, task: Task, step: PlanStep) -> Pose | None:
        if step.primitive in NEEDS_SUBGOAL:
            chosen = self.store.get_output(job.parent_id or "")
            if not chosen or "pose" not in chosen:
                raise RuntimeError(f"execute job {job.id} finds no chosen sub-goal from its select job {job.parent_id}")
            return Pose.model_validate(chosen["pose"])
        if step.primitive is Primitive.release or step.object is None:
            return None
        return self._observe(task.id).object_poses.get(step.object)

    def _execute(self, job: Job, task: Task, scene: SceneSpec) -> Outcome:
        plan = self._require_plan(job)
        index = job.step_index or 0
        step = plan.steps[index]
        subgoal = self._subgoal(job, task, step)
        feedback: ExecutionFeedback = self.clients.executor.step(
            task.id, StepRequest(step_id=job.id, step=step, subgoal=subgoal)
        )
        summary: dict[str, Any] = {
            "step": step.label(),
            "subgoal": None if subgoal is None else _pose_brief(subgoal),
            "success": feedback.success,
            "position_error_m": feedback.position_error_m,
            "orientation_error_deg": feedback.orientation_error_deg,
            "actions": feedback.actions,
            "sim_time_s": round(feedback.sim_time_s, 3),
        }
        output = {"feedback": feedback.model_dump(mode="json")}
        if not feedback.success:
            error = feedback.error or ErrorInfo(
                code=ErrorCode.internal_error, message=f"the executor reported step {index} failed without a reason"
            )
            return self._failure(job, task, error, summary=summary, output=output)
        if index + 1 < len(plan.steps):
            return Outcome(
                Status.succeeded,
                summary=summary,
                output=output,
                successors=[self._step_job(job, plan, index + 1)],
                progress=[f"attempt {job.attempt} step {index}: {step.label()} done"],
            )
        verdict = evaluate_target(scene, feedback.object_poses)
        summary["target"] = verdict.message
        if not verdict.success:
            error = ErrorInfo(
                code=ErrorCode.target_not_met,
                message=f"every step of attempt {job.attempt} ran, but the target is not met: {verdict.message}",
            )
            return self._failure(job, task, error, summary=summary, output=output)
        message = f"target reached in attempt {job.attempt}: {verdict.message}"
        return Outcome(
            Status.succeeded,
            summary=summary,
            output=output,
            task_update=TaskUpdate(
                status=Status.succeeded,
                result=verdict.result(success=True, replans=job.attempt, message=message),
                message=message,
            ),
            progress=[message],
        )

    def _held_after(self, task_id: str, attempt: int, plan: PlanSkeleton) -> str | None:
        """What the hand may still hold after an attempt's executed steps (None: nothing).

        A grasp that succeeded takes its object, a tool push that ran (even one that failed: the tool skill grasps
        the tool first) takes its tool, a release (even a failed one: it opens the fingers first) lets go.
        """
        held: str | None = None
        jobs = sorted(self._jobs(task_id, JobKind.execute, attempt), key=lambda j: j.step_index or 0)
        for j in jobs:
            if j.status not in (Status.succeeded, Status.failed) or j.step_index is None:
                continue
            step = plan.steps[j.step_index]
            if step.primitive is Primitive.release:
                held = None
            elif step.primitive is Primitive.grasp and j.status is Status.succeeded:
                held = step.object
            elif step.primitive is Primitive.push and step.params.get("tool"):
                held = str(step.params["tool"])
        return held

    def _release_held(self, job: Job, task: Task, plan: PlanSkeleton) -> dict[str, Any] | None:
        """Before a replan: open the hand if the failed attempt left something in it, so the next plan starts free.

        The executor's release opens the fingers where the hand is, withdraws and lifts it, then checks the object
        rests on the table. Its ``step_id`` derives from the reflect job's id, so a redelivered reflect job releases
        once. The outcome is recorded, never fatal: the reflection and the replan see the state it leaves.
        """
        held = self._held_after(task.id, job.attempt, plan)
        if held is None:
            return None
        step = PlanStep(primitive=Primitive.release)
        try:
            feedback = self.clients.executor.step(task.id, StepRequest(step_id=f"{job.id}-release", step=step))
        except ServiceCallError as exc:
            return {"held": held, "success": False, "error": exc.error.model_dump(mode="json")}
        out: dict[str, Any] = {"held": held, "success": feedback.success}
        if feedback.error is not None:
            out["error"] = feedback.error.model_dump(mode="json")
        return out

    def _reflect(self, job: Job, task: Task, scene: SceneSpec) -> Outcome:
        failed = self.store.get_job(job.parent_id or "")
        if failed is None or failed.error is None:
            raise RuntimeError(f"reflect job {job.id} finds no failed job {job.parent_id} with an error")
        plan = self._require_plan(job)
        failed_step = failed.step_index if failed.step_index is not None else 0
        released = self._release_held(job, task, plan) if job.attempt < task.options.max_replans else None
        obs = self._observe(task.id)
        image = self._save_png(task.id, f"attempt{job.attempt}-reflect-observation.png", obs.rgb)
        history = self._history(task.id, job.attempt)
        response = self._ask(
            job,
            "reflect",
            self.clients.planner.reflect,
            ReflectRequest(
                instruction=task.instruction,
                plan=plan,
                failed_step=failed_step,
                error=failed.error,
                observation=obs,
                history=history,
            ),
        )
        record = AttemptRecord(
            attempt=job.attempt,
            plan=plan,
            failed_step=failed_step,
            error=failed.error,
            reflection=response.reflection,
        )
        summary: dict[str, Any] = {
            "failed_step": failed_step,
            "error": failed.error.model_dump(mode="json"),
            "cause": _short(response.reflection.cause),
            "advice": _short(response.reflection.advice),
            "backend": response.backend,
            "observation": image,
            **({"released": released} if released is not None else {}),
        }
        output = {"record": record.model_dump(mode="json")}
        max_replans = task.options.max_replans
        if job.attempt < max_replans:
            progress = [
                f"attempt {job.attempt} failed: {response.reflection.cause}; "
                f"replanning ({job.attempt + 1} of {max_replans})"
            ]
            if released is not None:
                progress.insert(0, f"attempt {job.attempt}: released {released['held']!r} before replanning")
            return Outcome(
                Status.succeeded,
                summary=summary,
                output=output,
                successors=[new_job(task.id, JobKind.plan, job.attempt + 1, parent_id=job.id)],
                progress=progress,
            )
        verdict = evaluate_target(scene, obs.object_poses)
        errors = [
            f"attempt {r.attempt}: {r.error.code.value}: {r.error.message}" for r in [*history, record] if r.error
        ]
        message = f"failed after {job.attempt} replans (max {max_replans}); " + "; ".join(errors)
        return Outcome(
            Status.succeeded,
            summary=summary,
            output=output,
            task_update=TaskUpdate(
                status=Status.failed,
                error=failed.error,
                result=verdict.result(success=False, replans=job.attempt, message=message),
                message=message,
            ),
            progress=[f"no replans left: {message}"],
        )


def target_pose_of(scene: SceneSpec, step: PlanStep) -> Pose | None:
    """The task's target pose for a ``moveto`` whose place is the target (its face decides the placement)."""
    if step.primitive is Primitive.moveto and step.params.get("place") == "target" and scene.target.pose is not None:
        return scene.target.pose
    return None
