"""A task's replay: the recorded motion of its executed steps rendered once to ``replay-<n>.gif``.

The recordings come from the execute jobs' outputs (:func:`.views.motion_of`); the file is cached beside the
task's other artefacts and named by the number of recorded steps, so a task that executes another step gets
a new replay and a finished one is rendered only once. Renders of one task are serialised.
"""

from __future__ import annotations

import threading
from pathlib import Path

from adaptpnp.contracts.execution import MotionRecording
from services.gateway.dashboard.views import motion_of
from services.gateway.store import Store

_locks: dict[str, threading.Lock] = {}
_locks_guard = threading.Lock()


class NoRecordingError(LookupError):
    """The task has no recorded motion yet."""


def replay_file(store: Store, task_id: str, artifact_dir: str | Path, *, max_frames: int = 300) -> Path:
    """The task's replay GIF, rendered now if this many recorded steps were not rendered before."""
    from adaptpnp.sim.replay import ReplayStep, render_replay  # pybullet: only when a replay is asked for

    recorded = motion_of(store, task_id)
    if not recorded:
        raise NoRecordingError(
            f"task {task_id} has no recorded motion yet (no step executed, or the executor records nothing: "
            "EXECUTOR_RECORD_HZ=0)"
        )
    scene = store.get_scene(task_id)
    if scene is None:
        raise NoRecordingError(f"task {task_id} has no scene record to replay in")
    out = Path(artifact_dir) / task_id / f"replay-{len(recorded)}.gif"
    with _locks_guard:
        lock = _locks.setdefault(task_id, threading.Lock())
    with lock:
        if not out.is_file():
            steps = [
                ReplayStep(
                    label=f"attempt {r['attempt']} {r['label']}", motion=MotionRecording.model_validate(r["motion"])
                )
                for r in recorded
            ]
            tmp = out.with_suffix(".tmp.gif")
            render_replay(scene, steps, tmp, max_frames=max_frames)
            tmp.replace(out)
    return out
