"""What ``adaptpnp demo`` writes beside ``report.json`` to look at: the replay video (and, with ``--record``,
a Rerun recording, :mod:`adaptpnp_cli.rerun_log`).

The replay is the dashboard's: the executor's recorded motion of every executed step, rendered to an
animated GIF (``replay.gif``) by :func:`services.gateway.dashboard.replay.replay_file`.
"""

from __future__ import annotations

import logging
import shutil
from pathlib import Path
from typing import Any

log = logging.getLogger("adaptpnp.cli.recordings")


def write_replay(store: Any, task_id: str, artifact_dir: Path, out: Path) -> str | None:
    """Render the task's replay and copy it to ``out/replay.gif``; its file name, or None when nothing was recorded."""
    from services.gateway.dashboard.replay import NoRecordingError, replay_file

    try:
        path = replay_file(store, task_id, artifact_dir)
    except NoRecordingError as exc:
        log.info("no replay: %s", exc)
        return None
    except Exception as exc:  # the video is a by-product: a failure to draw it must not fail the demo
        log.warning("could not render the replay of %s: %s: %s", task_id, type(exc).__name__, exc)
        return None
    target = out / "replay.gif"
    shutil.copyfile(path, target)
    return target.name


def copy_recording(path: Path, out: Path) -> str | None:
    """Copy the gateway's ``task.rrd`` to ``out/recording.rrd``; its file name, or None when none was written."""
    if not path.is_file():
        return None
    target = out / "recording.rrd"
    shutil.copyfile(path, target)
    return target.name
