"""``adaptpnp bench``: a tiny real run writes consistent results; argument errors, tables and the docs."""

from __future__ import annotations

import dataclasses
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

import pytest

from adaptpnp.benchmarks import REGISTRY
from adaptpnp_cli import bench
from adaptpnp_cli.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[2]
TRIAL_KEYS = {"task", "seed", "success", "position_error_m", "orientation_error_deg", "replans", "errors", "wall_s"}


@pytest.mark.slow
def test_tiny_real_bench_writes_results_that_match_its_trials(tmp_path: Path) -> None:
    out = tmp_path / "bench"
    cmd = [sys.executable, "-m", "adaptpnp_cli.cli", "bench", "--planner", "oracle", "--tasks", "box"]
    cmd += ["--trials", "2", "--seed-base", "500", "--workers", "2", "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=400, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    progress = [line for line in proc.stdout.splitlines() if line.startswith("[") and "/2]" in line]
    assert len(progress) == 2 and all("box" in line for line in progress)
    assert "paper AdaptPNP" in proc.stdout and "9/10" in proc.stdout

    results = json.loads((out / "results.json").read_text())
    trials = results["trials"]
    assert [t["seed"] for t in trials] == [500, 501]  # trial i uses seed seed-base + i
    for t in trials:
        assert set(t) >= TRIAL_KEYS
        assert t["task"] == "box" and isinstance(t["success"], bool) and t["wall_s"] > 0
        assert isinstance(t["errors"], list) and isinstance(t["replans"], int)
        assert all({"code", "message"} <= set(e) for e in t["errors"])
        if t["success"]:  # success means the target condition was measured and met
            assert t["position_error_m"] < 0.03 and t["orientation_error_deg"] < 10
        assert (out / "artifacts" / t["task_id"]).is_dir()  # its images are kept
        assert Path(t["artifact_dir"]) == out / "artifacts" / t["task_id"]
        assert t["artifacts"] and all((Path(t["artifact_dir"]) / name).is_file() for name in t["artifacts"])
        assert t["ablation"] is None and t["max_replans"] == 3
    box = results["tasks"]["box"]
    assert box["trials"] == 2 and box["successes"] == sum(t["success"] for t in trials)
    assert box["paper_adaptpnp"] == 9
    assert results["median_episode_wall_s"] == pytest.approx(statistics.median(t["wall_s"] for t in trials), abs=1e-3)
    assert results["total_wall_s"] >= max(t["wall_s"] for t in trials)
    assert results["machine"]["cpu_count"] == os.cpu_count()
    assert results["command"].startswith("adaptpnp bench --planner oracle --tasks box --trials 2 --seed-base 500")
    assert results["all_trials_ran"] is True

    md = (out / "results.md").read_text()
    assert "| AdaptPNP (paper) | 9/10 |" in md
    assert f"| **ours: oracle planner** | **{box['successes']}/2** |" in md
    assert results["command"] in md


def test_unknown_task_and_bad_numbers_exit_2_before_running(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(["bench", "--tasks", "box,no_such_task", "--out", str(tmp_path)]) == 2
    assert "unknown task(s) no_such_task" in capsys.readouterr().err
    assert cli_main(["bench", "--tasks", "box", "--trials", "0", "--out", str(tmp_path)]) == 2
    assert cli_main(["bench", "--tasks", " , ", "--out", str(tmp_path)]) == 2
    assert not (tmp_path / "results.json").exists()


def test_tasks_are_resolved_in_the_papers_order() -> None:
    assert bench.resolve_tasks("all", "offline") == tuple(
        sorted(REGISTRY, key=lambda t: (bench.TASK_ORDER.index(t) if t in bench.TASK_ORDER else 99, t))
    )
    assert bench.resolve_tasks("box, box", "offline") == ("box",)


def test_oracle_needs_an_oracle_plan_in_every_task(monkeypatch: pytest.MonkeyPatch) -> None:

    monkeypatch.setitem(REGISTRY, "no_oracle_probe", dataclasses.replace(REGISTRY["box"], oracle_plan=None))
    with pytest.raises(bench.BenchError, match="no_oracle_probe define no oracle_plan"):
        bench.resolve_tasks("box,no_oracle_probe", "oracle")
    assert bench.resolve_tasks("no_oracle_probe", "offline") == ("no_oracle_probe",)


def test_trial_seeds_and_command_line() -> None:
    config = bench.BenchConfig(
        planner="oracle", tasks=("box", "edge"), trials=3, seed_base=40, workers=2, out=Path("out/x"), tasks_arg="all"
    )
    specs = config.trial_specs()
    assert [(s.task, s.seed) for s in specs] == [(t, 40 + i) for t in ("box", "edge") for i in range(3)]
    assert config.command() == (
        "adaptpnp bench --planner oracle --tasks all --trials 3 --seed-base 40 --workers 2 --out out/x --max-replans 3"
    )


def test_a_trial_that_cannot_run_is_an_error_not_a_failure(tmp_path: Path) -> None:
    spec = bench.TrialSpec(task="box", seed=1)
    record = bench.runner._run_trial(spec)  # this process built no stack: the trial cannot run
    assert record["infrastructure_error"] is True and record["success"] is False
    assert record["errors"][0]["code"] == "internal_error" and "no embedded stack" in record["errors"][0]["message"]
    run = bench.BenchRun(
        config=bench.BenchConfig(planner="oracle", tasks=("box",), trials=1, seed_base=1, workers=1, out=tmp_path),
        trials=[record],
    )
    assert not run.ok()
    assert run.to_json()["tasks"]["box"] == {
        "successes": 0,
        "trials": 1,
        "errored": 1,
        "paper_adaptpnp": 9,
        "paper_trials": 10,
        "model_usage": None,
    }


def test_custom_scene_form_sends_the_exported_spec() -> None:
    body = bench.task_body(bench.TrialSpec(task="box", seed=7, scene_form="custom"), "Move it.")
    assert body["scene"]["spec"]["name"] == "box-7"
    assert body["options"] == {"max_replans": 3, "seed": 7}
    assert bench.task_body(bench.TrialSpec(task="box", seed=7), "Move it.")["scene"] == {"benchmark": "box", "seed": 7}
    with pytest.raises(bench.BenchError, match="unknown ablation"):
        bench.task_body(bench.TrialSpec(task="box", seed=7, ablation="no-such"), "Move it.")


def test_results_table_lists_the_paper_rows_beside_ours() -> None:
    results = {
        "planner": "oracle",
        "ablation": None,
        "tasks_run": ["box", "tool_hook"],
        "tasks": {"box": {"successes": 10, "trials": 10}, "tool_hook": {"successes": 7, "trials": 10}},
    }
    md = bench.results_table_markdown(results, rows=("MPC", "AdaptPNP"))
    assert md.splitlines() == [
        "| | Box | Tool Hook |",
        "| --- | --- | --- |",
        "| MPC (paper) | 8/10 | 0/10 |",
        "| AdaptPNP (paper) | 9/10 | 6/10 |",
        "| **ours: oracle planner** | **10/10** | **7/10** |",
    ]
    ablation = bench.results_table_markdown(results, rows=("AdaptPNP w/o reflection",))
    assert "| AdaptPNP w/o reflection (paper) | - | 0/10 |" in ablation


def test_paper_rows_are_table_ii() -> None:
    assert bench.PAPER_TABLE_II["AdaptPNP"] == {
        "box": 9,
        "book": 7,
        "edge": 6,
        "wall": 8,
        "slope": 5,
        "slot": 9,
        "tool_hook": 6,
        "tool_pusher": 3,
    }
    assert set(bench.PAPER_TABLE_II) == {"MPC", "RL", "MOKA", "MolmoAct", "OpenVLA", "AdaptPNP"}
    assert all(set(row) == set(bench.TASK_ORDER) for row in bench.PAPER_TABLE_II.values())


def test_docstring_sections_are_parsed() -> None:
    doc = """Title line.

Description
    A box lies
    on the table.

Randomisation (per seed, uniform)
    +- 5 cm.
"""
    s = bench.docstring_sections(doc)
    assert s == {
        "": "Title line.",
        "Description": "A box lies on the table.",
        "Randomisation": "(per seed, uniform) +- 5 cm.",
    }


def test_benchmarks_doc_task_section_is_current() -> None:
    text = (ROOT / "docs" / "benchmarks.md").read_text()
    embedded = text.split(bench.DOCS_BEGIN, 1)[1].split(bench.DOCS_END, 1)[0]
    assert embedded == bench.tasks_markdown(), (
        "run `python -m adaptpnp_cli.bench --refresh-docs` and commit docs/benchmarks.md"
    )


def test_measured_results_are_embedded_unedited(tmp_path: Path) -> None:
    run = bench.BenchRun(
        config=bench.BenchConfig(planner="oracle", tasks=("box",), trials=2, seed_base=5, workers=1, out=tmp_path),
        trials=[
            {"task": "box", "seed": 5, "success": True, "wall_s": 10.0, "infrastructure_error": False},
            {"task": "box", "seed": 6, "success": False, "wall_s": 14.0, "infrastructure_error": False},
        ],
        total_wall_s=25.0,
        started_at="2026-01-01T00:00:00+00:00",
    )
    results = bench.write_results(run)
    assert results["median_episode_wall_s"] == 12.0 and results["tasks"]["box"]["successes"] == 1
    doc = tmp_path / "doc.md"
    doc.write_text(f"# Doc\n\n{bench.RESULTS_BEGIN}old\n{bench.RESULTS_END}\n\ntail\n")
    bench.embed_results(tmp_path / "results.json", doc)
    text = doc.read_text()
    assert "old" not in text and text.endswith("\n\ntail\n")
    assert "| **ours: oracle planner** | **1/2** |" in text
    assert "Total wall time 25.0 s; median episode wall time 12.0 s" in text
    assert (tmp_path / "results.md").read_text().split("\n", 2)[2].strip() in text


def test_ablations_change_the_task_request_and_nothing_else() -> None:
    plain = bench.task_body(bench.TrialSpec(task="box", seed=7), "Move it.")
    one_shot = bench.task_body(bench.TrialSpec(task="box", seed=7, ablation="no-reflection"), "Move it.")
    no_pose = bench.task_body(bench.TrialSpec(task="box", seed=7, ablation="no-pose"), "Move it.")
    assert one_shot["options"] == {"max_replans": 0, "seed": 7}
    assert no_pose["options"] == {"max_replans": 3, "seed": 7, "subgoals": "keypoint"}
    assert plain["scene"] == one_shot["scene"] == no_pose["scene"]
    from adaptpnp.contracts import TaskCreate

    assert TaskCreate.model_validate(no_pose).options.subgoals == "keypoint"  # the gateway accepts the option
    assert set(bench.ABLATION_PAPER_ROWS) == set(bench.ABLATIONS)
    assert all(row in bench.PAPER_TABLE_IV for row in bench.ABLATION_PAPER_ROWS.values())


def test_no_reflection_runs_with_zero_replans_and_says_so_in_the_command() -> None:
    import argparse

    p = argparse.ArgumentParser()
    bench.add_arguments(p)
    args = p.parse_args(["--out", "out/x", "--tasks", "box", "--ablation", "no-reflection"])
    assert args.ablation == "no-reflection"
    config = bench.BenchConfig(
        planner="offline",
        tasks=("box",),
        trials=1,
        seed_base=3,
        workers=1,
        out=Path("out/x"),
        max_replans=0,
        ablation="no-reflection",
    )
    assert config.command().endswith("--max-replans 0 --ablation no-reflection")
    assert [s.ablation for s in config.trial_specs()] == ["no-reflection"]
    with pytest.raises(SystemExit):
        p.parse_args(["--out", "out/x", "--ablation", "no-such"])


def test_paper_rows_are_table_iv() -> None:
    assert bench.PAPER_TABLE_IV == {
        "AdaptPNP w/o pose": {"book": 3, "wall": 2, "slot": 4, "tool_hook": 1},
        "AdaptPNP w/o reflection": {"book": 0, "wall": 1, "slot": 0, "tool_hook": 0},
        "AdaptPNP": {"book": 7, "wall": 8, "slot": 9, "tool_hook": 6},
    }
    assert bench.PAPER_ROWS == (
        "MPC",
        "RL",
        "MOKA",
        "MolmoAct",
        "OpenVLA",
        "AdaptPNP",
        "AdaptPNP w/o pose",
        "AdaptPNP w/o reflection",
    )


def test_combined_table_puts_every_run_beside_the_paper_rows() -> None:
    def run(ablation, counts):  # type: ignore[no-untyped-def]
        return {
            "planner": "offline",
            "ablation": ablation,
            "tasks_run": list(counts),
            "tasks": {t: {"successes": n, "trials": 10, "errored": 0} for t, n in counts.items()},
        }

    md = bench.combined_table_markdown(
        [
            run(None, {"book": 9, "tool_hook": 10}),
            run("no-reflection", {"tool_hook": 0, "book": 0}),
            run("no-pose", {"book": 2}),
        ]
    )
    lines = md.splitlines()
    assert lines[0] == "| | Book | Tool Hook |"
    assert "| MOKA (paper) | 0/10 | 1/10 |" in lines
    assert "| AdaptPNP w/o pose (paper) | 3/10 | 1/10 |" in lines
    assert "| AdaptPNP w/o reflection (paper) | 0/10 | 0/10 |" in lines
    assert lines[-3:] == [
        "| **ours: offline planner** | **9/10** | **10/10** |",
        "| **ours: offline planner, no-reflection** | **0/10** | **0/10** |",
        "| **ours: offline planner, no-pose** | **2/10** | - |",
    ]
    results = {
        **run("no-pose", {"book": 2}),
        "command": "c",
        "machine": {"cpu_count": 2, "platform": "p"},
        "workers": 1,
        "started_at": "s",
        "total_wall_s": 1.0,
        "median_episode_wall_s": 1.0,
    }
    single = bench.results_markdown(results)
    assert "ablation no-pose" in single.splitlines()[0] and "| MPC (paper) | 1/10 |" in single
    assert "Ablation `no-pose`: 2D keypoint plus depth" in single
