"""``adaptpnp bench-twin`` end to end with tiny sizes: real workers over a private Redis, the JSON it writes.

The figures themselves depend on the machine and are not asserted against targets here; the test
checks that every figure is measured (a positive finite number) under the names REQUIRED_KEYS lists.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from adaptpnp_cli.bench_twin import REQUIRED_KEYS
from adaptpnp_cli.cli import main

pytestmark = pytest.mark.slow


def test_bench_twin_writes_every_figure(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "twin.json"
    argv = ["bench-twin", "--n-single", "24", "--n-clutter", "12", "--chunk-size", "6", "--job-candidates", "8"]
    argv += ["--job-repeats", "1", "--round-trips", "2", "--timeout-s", "60", "--no-grasp-job", "--json", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    figures = json.loads(out.read_text())
    assert list(figures)[: len(REQUIRED_KEYS)] == list(REQUIRED_KEYS)
    for key in (*REQUIRED_KEYS, "celery_round_trip_ms", "two_workers_single_object_per_s", "worker_cores_1"):
        value = figures[key]
        assert isinstance(value, float) and math.isfinite(value) and value > 0, (key, value)
        assert f"{key}: " in printed or key not in REQUIRED_KEYS
    assert figures["job_n_images"] == 4  # the job rendered its top four
    assert set(figures["inline"]) >= {"single_object_per_s", "clutter_per_s", "job_with_renders_s"}
    assert all(v > 0 for v in figures["inline"].values())
    assert figures["config"]["n_single"] == 24 and figures["machine"]["cpu_count"] >= 1
    assert "[bench-twin] 2 process(es), single: 24 candidates" in printed  # progress lines


def test_bench_twin_rejects_bad_sizes(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench-twin", "--n-single", "0"]) == 2
    assert "sizes must be at least 1" in capsys.readouterr().err
