"""The paper's 'w/o pose' ablation (task option ``subgoals="keypoint"``): a sub-goal from a 2D keypoint.

With this option the ``sample`` job samples nothing: the planner grounds the step's place (``"target"``
too) to a pixel, the pixel is back-projected through the depth image, and the sub-goal is the object at
its resting height above that point with a fixed orientation (:func:`keypoint_subgoal`). The ``execute``
job follows directly: no twin sampling, no ``select``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from adaptpnp.contracts import Job, JobKind, Pose, Primitive, SceneSpec, Status, Task
from adaptpnp.contracts.scene import ObjectSpec
from adaptpnp.geometry import box_corners, quat_from_axis_angle, quat_multiply, quat_to_matrix
from services.gateway.jobs.chain import new_job
from services.gateway.jobs.context import JobContext, JobOutcome, failed, pose_brief
from services.gateway.jobs.grounding import GroundingError, ground

#: Below this horizontal distance (metres) from the object, a keypoint gives no direction to tip toward.
KEYPOINT_MIN_DIRECTION_M = 0.005


def keypoint_subgoal(obj: ObjectSpec, current: Pose, point: tuple[float, float, float], primitive: Primitive) -> Pose:
    """A sub-goal from a 3D keypoint with a fixed orientation.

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


def run_keypoint(ctx: JobContext, job: Job, task: Task, scene: SceneSpec) -> JobOutcome:
    """The keypoint sub-goal of step ``job.step_index`` (a ``sample`` job under ``subgoals="keypoint"``).

    A step without a place keeps the object's current position as its keypoint.
    """
    plan = ctx.require_plan(job)
    index = job.step_index or 0
    step = plan.steps[index]
    has_place = step.params.get("place") is not None
    obs = ctx.observe(task.id, depth=has_place)
    prefix = f"attempt{job.attempt}-step{index}"
    name = step.object or scene.target.object
    current = obs.object_poses.get(name)
    if current is None:
        raise RuntimeError(f"the observation has no pose of {name!r}; observed: {sorted(obs.object_poses)}")
    grounding: dict[str, Any] | None = None
    if has_place:
        try:
            point, grounding = ground(ctx, job, task, step, obs, prefix)
        except GroundingError as exc:
            return failed(exc.error, summary={"step": step.label(), "grounding": exc.summary})
    else:
        point = tuple(current.position)  # type: ignore[assignment]
    pose = keypoint_subgoal(scene.object(name), current, point, step.primitive)
    summary: dict[str, Any] = {
        "step": step.label(),
        "subgoals": "keypoint",
        "keypoint": [round(c, 4) for c in point],
        **({"grounding": grounding} if grounding is not None else {}),
        "pose": pose_brief(pose),
    }
    return JobOutcome(
        Status.succeeded,
        summary=summary,
        output={"pose": pose.model_dump(mode="json")},
        successors=[new_job(task.id, JobKind.execute, job.attempt, step_index=index, parent_id=job.id)],
        progress=[f"attempt {job.attempt} step {index}: keypoint sub-goal at {summary['keypoint']} (no pose sampling)"],
    )
