"""A task run with ``options.record`` writes a Rerun recording the Rerun CLI verifies and that holds the scene,
the camera images, the candidates, the chosen sub-goal and the trajectory (skipped without the rerun extra)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from adaptpnp_cli.embedded import EmbeddedStack

pytestmark = pytest.mark.slow


def test_a_recorded_task_writes_an_rrd_with_its_scene_and_subgoals(tmp_path: Path) -> None:
    pytest.importorskip("rerun", reason="rerun-sdk is the optional extra: pip install -e '.[rerun]'")
    cli = shutil.which("rerun")
    if cli is None:
        pytest.skip("the rerun CLI (installed with rerun-sdk) is not on the PATH")
    artifacts = tmp_path / "artifacts"
    with EmbeddedStack(artifacts) as stack:
        task_id = stack.submit(
            {"instruction": "push the box onto the target", "scene": {"benchmark": "box"}, "options": {"record": True}}
        )
        task = stack.run(task_id)
    assert task.status.value == "succeeded"
    rrd = artifacts / task_id / "task.rrd"
    assert rrd.is_file() and rrd.stat().st_size > 10_000
    verify = subprocess.run([cli, "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=60)
    assert verify.returncode == 0, verify.stdout + verify.stderr
    printed = subprocess.run([cli, "rrd", "print", str(rrd)], capture_output=True, text=True, timeout=60).stdout
    for entity in (
        "/world/table",
        "/world/target",
        "/world/objects/box",
        "/world/trajectories/box",
        "/world/subgoals/attempt1/step0/candidates",
        "/world/subgoals/attempt1/step0/chosen",
        "/camera/attempt0",
        "/arm/joint0",
        "/log",
    ):
        assert entity in printed, entity


def test_without_the_option_no_recording_is_written(tmp_path: Path) -> None:
    artifacts = tmp_path / "artifacts"
    with EmbeddedStack(artifacts) as stack:
        task_id = stack.submit(
            {"instruction": "push", "scene": {"benchmark": "box"}, "options": {"max_replans": 0, "n_candidates": 8}}
        )
        stack.run(task_id)
    assert not (artifacts / task_id / "task.rrd").exists()
