"""``adaptpnp demo``: the embedded stack runs Box end to end and writes its report; exit codes say what happened."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from adaptpnp_cli.embedded import run_demo

pytestmark = pytest.mark.slow


def test_demo_command_succeeds_on_box_and_writes_the_report(tmp_path: Path) -> None:
    out = tmp_path / "box-0"
    proc = subprocess.run(
        [sys.executable, "-m", "adaptpnp_cli.cli", "demo", "--task", "box", "--seed", "0", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "[   plan] attempt 0 started" in proc.stdout  # progress is shown while it runs
    report = json.loads((out / "report.json").read_text())
    assert report["task"] == "box" and report["seed"] == 0 and report["success"] is True
    assert report["position_error_m"] < 0.03 and report["orientation_error_deg"] < 10
    assert report["replans"] == len(report["attempts"]) - 1
    last = report["attempts"][-1]
    assert last["plan"]["steps"][0]["primitive"] == "push"
    assert last["subgoals"] and len(last["subgoals"][0]["pose"]["position"]) == 3
    for image in report["images"]:
        assert (out / image).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert any("candidate" in i for i in report["images"])


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_demo_succeeds_on_box_seeds_1_to_4(tmp_path: Path, seed: int) -> None:
    assert run_demo(task="box", seed=seed, out=tmp_path, quiet=True) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["success"] and report["position_error_m"] < 0.03


def test_demo_exit_codes_for_failure_and_error(tmp_path: Path) -> None:
    # no replans allowed: the offline planner's first, direct grasp cannot work on the wide box
    assert run_demo(task="box", seed=0, out=tmp_path / "fail", max_replans=0, quiet=True) == 1
    report = json.loads((tmp_path / "fail" / "report.json").read_text())
    assert report["success"] is False and report["attempts"][0]["error"]["code"] == "no_grasp_found"
    assert run_demo(task="no-such-task", seed=0, out=tmp_path / "err", quiet=True) == 2
