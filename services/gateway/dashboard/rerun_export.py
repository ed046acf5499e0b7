"""A task as a Rerun recording (``.rrd``) for deep inspection: the 3D scene over simulated time, the camera
images, every step's candidate poses and chosen sub-goal, the objects' trajectories and the arm's joints.

Why Rerun rather than MCAP/Foxglove: the records here are Python objects (poses, images, text), not ROS
messages; Rerun's SDK logs them as typed 3D archetypes (boxes with a pose per frame, points, line strips,
images, scalars, text) in a few calls, and ``rerun task.rrd`` opens the file in one command with its own
viewer, no account and no schemas to declare. MCAP would be the choice for a ROS stack or long-term archives
(its format is stable; an ``.rrd`` must be opened with a viewer of the SDK's version). ``rerun-sdk`` is an
optional extra (``pip install -e '.[rerun]'``); without it :func:`write_rrd` raises
:class:`RerunUnavailableError` with that command.

Entities: ``world/table``, ``world/fixtures/<name>``, ``world/target``, ``world/objects/<name>`` (a box of the
object's size, posed per recorded frame on the ``sim_time`` timeline), ``world/trajectories/<name>``,
``world/subgoals/attempt<k>/step<i>/candidates`` (points labelled with index and score) and ``.../chosen`` (a
box at the chosen pose), ``camera/attempt<k>`` (the observation image), ``arm/joint<j>`` (scalars) and
``log`` (plans, errors and reflections as text).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from adaptpnp.contracts import JobKind
from adaptpnp.contracts.execution import MotionRecording
from services.gateway.store import Store


class RerunUnavailableError(RuntimeError):
    """The optional ``rerun-sdk`` is not installed."""


def _half(size: Any) -> list[float]:
    return [float(v) / 2 for v in size]


def write_rrd(store: Store, task_id: str, artifact_dir: str | Path, out: str | Path) -> Path:
    """Write the task's recording to ``out`` (``.rrd``); returns the path."""
    try:
        import rerun as rr
    except ImportError as exc:
        raise RerunUnavailableError(
            "rerun-sdk is not installed; install the optional extra: pip install -e '.[rerun]'"
        ) from exc
    task = store.require_task(task_id)
    scene = store.get_scene(task_id)
    if scene is None:
        raise LookupError(f"task {task_id} has no scene record")
    folder = Path(artifact_dir) / task_id
    rec = rr.RecordingStream("adaptpnp", recording_id=task_id)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    rec.save(str(out))

    t = scene.table
    rec.log(
        "world/table",
        rr.Boxes3D(
            centers=[[0.0, 0.0, t.height - 0.01]],
            half_sizes=[[t.size[0] / 2, t.size[1] / 2, 0.01]],
            colors=[[190, 160, 120]],
            fill_mode="solid",
        ),
        static=True,
    )
    for f in scene.fixtures:
        rec.log(
            f"world/fixtures/{f.name}",
            rr.Boxes3D(
                centers=[f.pose.position],
                half_sizes=[_half(f.size)],
                quaternions=[rr.Quaternion(xyzw=f.pose.orientation)],
                colors=[[120, 120, 130]],
                fill_mode="solid",
            ),
            static=True,
        )
    sizes = {o.name: o.size for o in scene.objects}
    target = scene.target
    if target.pose is not None:
        rec.log(
            "world/target",
            rr.Boxes3D(
                centers=[target.pose.position],
                half_sizes=[_half(sizes.get(target.object, (0.05, 0.05, 0.05)))],
                quaternions=[rr.Quaternion(xyzw=target.pose.orientation)],
                colors=[[60, 200, 90, 120]],
                labels=[f"target of {target.object}"],
            ),
            static=True,
        )
    elif target.region is not None:
        rec.log(
            "world/target",
            rr.Boxes3D(centers=[target.region.center], half_sizes=[target.region.half_extents], colors=[[60, 200, 90]]),
            static=True,
        )
    rec.set_time("sim_time", duration=0.0)
    for o in scene.objects:
        rec.log(
            f"world/objects/{o.name}",
            rr.Boxes3D(half_sizes=[_half(o.size)], colors=[[220, 80, 50]], fill_mode="solid", labels=[o.name]),
            static=True,
        )
        rec.log(
            f"world/objects/{o.name}",
            rr.Transform3D(translation=o.pose.position, quaternion=rr.Quaternion(xyzw=o.pose.orientation)),
        )

    clock = 0.0
    trajectories: dict[str, list[list[float]]] = {}
    for job in store.list_jobs(task_id):
        rec.set_time("sim_time", duration=clock)
        summary = job.summary
        where = f"attempt{job.attempt}" + ("" if job.step_index is None else f"/step{job.step_index}")
        if job.kind is JobKind.plan:
            image = summary.get("observation")
            if image and (folder / image).is_file():
                rec.log(f"camera/attempt{job.attempt}", rr.EncodedImage(path=folder / image))
            rec.log("log", rr.TextLog(f"attempt {job.attempt} plan: {' -> '.join(summary.get('plan') or [])}"))
        elif job.kind is JobKind.sample and summary.get("candidates"):
            views = summary["candidates"]
            rec.log(
                f"world/subgoals/{where}/candidates",
                rr.Points3D(
                    [v["pose"]["position"] for v in views],
                    labels=[f"#{v['index']} {v['score']:.3f}" for v in views],
                    radii=0.008,
                    colors=[[250, 200, 40]],
                ),
            )
        elif job.kind is JobKind.select:
            output = store.get_output(job.id) or {}
            pose = output.get("pose")
            if pose:
                obj = (summary.get("step") or "").split("(", 1)[-1].split(",", 1)[0].rstrip(")")
                rec.log(
                    f"world/subgoals/{where}/chosen",
                    rr.Boxes3D(
                        centers=[pose["position"]],
                        half_sizes=[_half(sizes.get(obj, (0.04, 0.04, 0.04)))],
                        quaternions=[rr.Quaternion(xyzw=pose["orientation"])],
                        colors=[[250, 160, 0]],
                        labels=[f"chosen #{summary.get('index')}"],
                    ),
                )
        elif job.kind is JobKind.execute:
            motion = ((store.get_output(job.id) or {}).get("feedback") or {}).get("motion")
            if motion:
                recording = MotionRecording.model_validate(motion)
                for frame in recording.frames:
                    rec.set_time("sim_time", duration=clock + frame.t)
                    for name, pose in frame.objects.items():
                        rec.log(
                            f"world/objects/{name}",
                            rr.Transform3D(translation=pose[:3], quaternion=rr.Quaternion(xyzw=pose[3:])),
                        )
                        trajectories.setdefault(name, []).append(pose[:3])
                    for j, value in zip(recording.joint_indices, frame.joints, strict=False):
                        rec.log(f"arm/joint{j}", rr.Scalars(value))
                if recording.frames:
                    clock += recording.frames[-1].t
        if job.error is not None:
            rec.log("log", rr.TextLog(f"{job.kind.value} {where}: {job.error.code.value}: {job.error.message}"))
        if job.kind is JobKind.reflect and summary.get("cause"):
            rec.log("log", rr.TextLog(f"reflection: {summary['cause']} advice: {summary.get('advice', '')}"))
    for name, points in trajectories.items():
        rec.log(f"world/trajectories/{name}", rr.LineStrips3D([points], colors=[[220, 80, 50]]), static=True)
    message = task.result.message if task.result else (task.error.message if task.error else task.status.value)
    rec.log("log", rr.TextLog(f"task {task.status.value}: {message}"))
    rec.flush()
    return out
