"""``adaptpnp bench``: run benchmark episodes in parallel and compare them with the paper's Table II.

Each trial is one full episode (plan -> sample -> select -> execute -> reflect -> replan) through the
embedded stack (:class:`adaptpnp_cli.embedded.EmbeddedStack`: the real four apps in one process) with the
planner backend given. Trials run in a pool of worker processes started with the ``spawn`` context
(pybullet state must never cross a fork); each process builds its stack once and reuses it for all the
trials it is handed. Trial ``i`` of a task uses seed ``seed_base + i``.

Output: one progress line per finished trial, then per task the successes beside the paper's
AdaptPNP row, and ``DIR/results.json`` (per task ``successes`` and ``trials``; every trial with
``task``, ``seed``, ``success``, ``position_error_m``, ``orientation_error_deg``, ``replans``,
``errors``, ``wall_s``; the command line, the machine, total and median episode wall time) and
``DIR/results.md`` (the same table in markdown).

The paper's rows are data here (:data:`PAPER_TABLE_II`, :data:`PAPER_TABLE_IV`) so other rows
(baselines, ablations) can be printed beside ours. An ablation name travels with every trial
(:attr:`TrialSpec.ablation`) into :func:`task_body`, the one place that turns a trial into a task
request; :data:`ABLATIONS` lists the ablations this version knows: ``no-reflection`` (max replans 0:
the first plan's outcome is final) and ``no-pose`` (task option ``subgoals="keypoint"``: 2D keypoint
plus depth sub-goals with a fixed orientation, no twin sampling or selection), the paper's Table IV rows.
Every trial records its seed, success, errors, replans, wall time and its artefacts (the images of
its plan, grounding, candidate and reflection steps under ``DIR/artifacts/<task id>/``).

``python -m adaptpnp_cli.bench --combine R1/results.json R2/results.json ...`` prints one markdown table
with the paper's Table II and Table IV rows and a row for each run (e.g. the full loop and its ablations).

``python -m adaptpnp_cli.bench --refresh-docs`` rewrites the task section of ``docs/benchmarks.md``
from the registry's docstrings (:func:`tasks_markdown`); a test checks the doc is current.
``python -m adaptpnp_cli.bench --embed-results DIR/results.json`` puts a run's table, command and times
into the doc's measured-results section unedited.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import platform
import shlex
import statistics
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

#: Task names in the paper's column order.
TASK_ORDER: tuple[str, ...] = ("box", "book", "edge", "wall", "slope", "slot", "tool_hook", "tool_pusher")

#: Column headings as the paper writes them.
TASK_LABELS: dict[str, str] = {
    "box": "Box",
    "book": "Book",
    "edge": "Edge",
    "wall": "Wall",
    "slope": "Slope",
    "slot": "Slot",
    "tool_hook": "Tool Hook",
    "tool_pusher": "Tool Pusher",
}

#: The paper's Table II (simulation, successes out of 10 trials per task), row name -> task -> successes.
PAPER_TABLE_II: dict[str, dict[str, int]] = {
    "MPC": dict(zip(TASK_ORDER, (8, 1, 0, 0, 0, 0, 0, 0), strict=True)),
    "RL": dict(zip(TASK_ORDER, (9, 3, 0, 0, 0, 0, 0, 0), strict=True)),
    "MOKA": dict(zip(TASK_ORDER, (2, 0, 1, 3, 2, 1, 1, 0), strict=True)),
    "MolmoAct": dict(zip(TASK_ORDER, (3, 0, 0, 0, 1, 0, 0, 0), strict=True)),
    "OpenVLA": dict(zip(TASK_ORDER, (1, 0, 0, 0, 0, 0, 0, 0), strict=True)),
    "AdaptPNP": dict(zip(TASK_ORDER, (9, 7, 6, 8, 5, 9, 6, 3), strict=True)),
}

#: The paper's Table IV (ablations, out of 10; only these four tasks were run).
PAPER_TABLE_IV: dict[str, dict[str, int]] = {
    "AdaptPNP w/o pose": {"book": 3, "wall": 2, "slot": 4, "tool_hook": 1},
    "AdaptPNP w/o reflection": {"book": 0, "wall": 1, "slot": 0, "tool_hook": 0},
    "AdaptPNP": {"book": 7, "wall": 8, "slot": 9, "tool_hook": 6},
}

#: Trials per task in the paper.
PAPER_TRIALS = 10

#: Ablations this version can run, name -> what it changes.
ABLATIONS: dict[str, str] = {
    "no-reflection": "plan once, never replan (max replans 0): the first plan's outcome is final",
    "no-pose": "2D keypoint plus depth sub-goals with a fixed orientation (the current one; a 90-degree tip toward "
    "the keypoint for rotate), no sampling in the twin and no selection (task option subgoals='keypoint')",
}

#: The paper's Table IV row each ablation corresponds to.
ABLATION_PAPER_ROWS: dict[str, str] = {
    "no-reflection": "AdaptPNP w/o reflection",
    "no-pose": "AdaptPNP w/o pose",
}

#: Paper rows every results table shows: Table II, then Table IV's ablation rows.
PAPER_ROWS: tuple[str, ...] = (*PAPER_TABLE_II, "AdaptPNP w/o pose", "AdaptPNP w/o reflection")

#: Planner backends the benchmark can use.
PLANNERS: tuple[str, ...] = ("oracle", "offline", "openai")

#: Docstring section headings every task module must have (a heading may carry a parenthesised note).
REQUIRED_SECTIONS: tuple[str, ...] = ("Description", "Randomisation", "Success condition")

DOCS_PATH = Path(__file__).resolve().parent.parent / "docs" / "benchmarks.md"
DOCS_BEGIN = "<!-- tasks:begin -->\n"
DOCS_END = "<!-- tasks:end -->"


# ------------------------------------------------------------------------------ configuration


@dataclass(frozen=True)
class TrialSpec:
    """One trial: a task, its seed and how to run it. Plain data, so it pickles to a worker process."""

    task: str
    seed: int
    planner: str = "oracle"
    max_replans: int = 3
    ablation: str | None = None
    scene_form: str = "benchmark"


@dataclass(frozen=True)
class BenchConfig:
    """What ``adaptpnp bench`` was asked to run."""

    planner: str
    tasks: tuple[str, ...]
    trials: int
    seed_base: int
    workers: int
    out: Path
    max_replans: int = 3
    ablation: str | None = None
    tasks_arg: str | None = None

    def command(self) -> str:
        """The ``adaptpnp bench`` command line that runs this configuration."""
        parts = ["adaptpnp", "bench", "--planner", self.planner, "--tasks", self.tasks_arg or ",".join(self.tasks)]
        parts += ["--trials", str(self.trials), "--seed-base", str(self.seed_base), "--workers", str(self.workers)]
        parts += ["--out", str(self.out), "--max-replans", str(self.max_replans)]
        if self.ablation is not None:
            parts += ["--ablation", self.ablation]
        return shlex.join(parts)

    def trial_specs(self) -> list[TrialSpec]:
        """Every trial, task by task: trial ``i`` of a task has seed ``seed_base + i``."""
        return [
            TrialSpec(
                task=t,
                seed=self.seed_base + i,
                planner=self.planner,
                max_replans=self.max_replans,
                ablation=self.ablation,
            )
            for t in self.tasks
            for i in range(self.trials)
        ]


class BenchError(Exception):
    """The benchmark could not be run as asked (bad task list, a task without an oracle, ...)."""


def resolve_tasks(arg: str, planner: str) -> tuple[str, ...]:
    """Task names from ``--tasks`` (``all`` or a comma list), in the paper's order, checked against the registry.

    With the oracle planner every task must define ``oracle_plan``; otherwise :class:`BenchError` names the
    ones that do not.
    """
    import importlib

    from adaptpnp.benchmarks import REGISTRY

    known = sorted(REGISTRY)
    if arg.strip() == "all":
        wanted = list(known)
    else:
        wanted = [t.strip() for t in arg.split(",") if t.strip()]
        if not wanted:
            raise BenchError(f"--tasks is empty; give 'all' or a comma list of {', '.join(known)}")
        unknown = [t for t in wanted if t not in REGISTRY]
        if unknown:
            raise BenchError(f"unknown task(s) {', '.join(unknown)}; registered tasks: {', '.join(known)}")
    order = {t: i for i, t in enumerate(TASK_ORDER)}
    tasks = tuple(sorted(dict.fromkeys(wanted), key=lambda t: (order.get(t, len(order)), t)))
    if planner == "oracle":
        missing = [
            t
            for t in tasks
            if not callable(getattr(importlib.import_module(f"adaptpnp.benchmarks.{t}"), "oracle_plan", None))
        ]
        if missing:
            raise BenchError(
                f"task(s) {', '.join(missing)} define no oracle_plan(description), so the oracle planner cannot run "
                "them; leave them out of --tasks or use --planner offline"
            )
    return tasks


# ------------------------------------------------------------------------------ one trial

#: The embedded stack of this worker process (built once by :func:`_init_worker`).
_STACK: Any = None
_STACK_PLANNER: str | None = None


def task_body(spec: TrialSpec, instruction: str) -> dict[str, Any]:
    """The ``POST /v1/tasks`` body of a trial (the hook where an ablation changes the request).

    ``scene_form="benchmark"`` sends the task name and seed; ``"custom"`` sends the task's exported scene
    spec as a user's own scene. The episode seed is the trial seed in both forms, so both run the same episode.
    """
    if spec.ablation is not None and spec.ablation not in ABLATIONS:
        raise BenchError(f"unknown ablation {spec.ablation!r}; known: {', '.join(ABLATIONS) or 'none'}")
    if spec.scene_form == "benchmark":
        scene: dict[str, Any] = {"benchmark": spec.task, "seed": spec.seed}
    elif spec.scene_form == "custom":
        from adaptpnp.benchmarks import get

        scene = {"spec": get(spec.task).make_scene(spec.seed).model_dump(mode="json")}
    else:
        raise BenchError(f"unknown scene form {spec.scene_form!r}; use 'benchmark' or 'custom'")
    options: dict[str, Any] = {"max_replans": spec.max_replans, "seed": spec.seed}
    if spec.ablation == "no-reflection":
        options["max_replans"] = 0
    elif spec.ablation == "no-pose":
        options["subgoals"] = "keypoint"
    return {"instruction": instruction, "scene": scene, "options": options}


def _init_worker(planner: str, artifact_dir: str) -> None:
    """Pool initializer: this process's own embedded stack (its own pybullet clients), reused by every trial."""
    global _STACK, _STACK_PLANNER
    import logging

    from adaptpnp_cli.embedded import EmbeddedStack

    logging.basicConfig(level=logging.WARNING)
    _STACK = EmbeddedStack(Path(artifact_dir), planner_backend=planner)
    _STACK_PLANNER = planner


def trial_errors(stack: Any, task: Any) -> list[dict[str, Any]]:
    """Every error met on the way, in job order: attempt, job kind, step, code and message."""
    errors: list[dict[str, Any]] = []
    for job in stack.jobs(task.id):
        if job.error is not None:
            errors.append(
                {
                    "attempt": job.attempt,
                    "job": job.kind.value,
                    "step_index": job.step_index,
                    "code": job.error.code.value,
                    "message": job.error.message,
                }
            )
    if task.error is not None and not any(
        e["code"] == task.error.code.value and e["message"] == task.error.message for e in errors
    ):
        errors.append(
            {
                "attempt": task.attempt,
                "job": None,
                "step_index": None,
                "code": task.error.code.value,
                "message": task.error.message,
            }
        )
    return errors


def run_trial_on(stack: Any, spec: TrialSpec) -> dict[str, Any]:
    """Run one trial as a full episode on an embedded stack; the trial's record for ``results.json``."""
    from adaptpnp.benchmarks import get
    from adaptpnp.errors import INFRASTRUCTURE

    started = time.monotonic()
    body = task_body(spec, get(spec.task).instruction)
    task_id = stack.submit(body)
    task = stack.run(task_id)
    result = task.result
    infra = bool(task.error and task.error.code in INFRASTRUCTURE) or not task.status.terminal
    folder = Path(stack.artifact_dir) / task.id
    return {
        "task": spec.task,
        "seed": spec.seed,
        "scene_form": spec.scene_form,
        "ablation": spec.ablation,
        "max_replans": body["options"]["max_replans"],
        "success": bool(result and result.success),
        "position_error_m": result.position_error_m if result else None,
        "orientation_error_deg": result.orientation_error_deg if result else None,
        "in_region": result.in_region if result else None,
        "replans": result.replans if result else task.attempt,
        "errors": trial_errors(stack, task),
        "status": task.status.value,
        "message": result.message if result else (task.error.message if task.error else ""),
        "infrastructure_error": infra,
        "task_id": task.id,
        "artifact_dir": str(folder),
        "artifacts": sorted(f.name for f in folder.iterdir()) if folder.is_dir() else [],
        "worker_pid": os.getpid(),
        "wall_s": round(time.monotonic() - started, 3),
    }


def _run_trial(spec: TrialSpec) -> dict[str, Any]:
    """Pool entry point: run a trial on this process's stack; an exception becomes a failed, errored record."""
    started = time.monotonic()
    try:
        if _STACK is None or spec.planner != _STACK_PLANNER:
            raise RuntimeError(f"worker {os.getpid()} has no embedded stack for planner {spec.planner!r}")
        return run_trial_on(_STACK, spec)
    except Exception as exc:
        return crashed_trial(spec, f"{type(exc).__name__}: {exc}", time.monotonic() - started, traceback.format_exc())


def crashed_trial(spec: TrialSpec, message: str, wall_s: float, detail: str = "") -> dict[str, Any]:
    """The record of a trial that could not run (an error of the benchmark, not a task failure)."""
    return {
        "task": spec.task,
        "seed": spec.seed,
        "scene_form": spec.scene_form,
        "ablation": spec.ablation,
        "max_replans": spec.max_replans,
        "success": False,
        "position_error_m": None,
        "orientation_error_deg": None,
        "in_region": None,
        "replans": 0,
        "errors": [{"attempt": None, "job": None, "step_index": None, "code": "internal_error", "message": message}],
        "status": "error",
        "message": message,
        "infrastructure_error": True,
        "task_id": None,
        "artifact_dir": None,
        "artifacts": [],
        "worker_pid": os.getpid(),
        "wall_s": round(wall_s, 3),
        "traceback": detail,
    }


# ------------------------------------------------------------------------------ the run


@dataclass
class BenchRun:
    """Everything a benchmark run produced."""

    config: BenchConfig
    trials: list[dict[str, Any]] = field(default_factory=list)
    total_wall_s: float = 0.0
    started_at: str = ""
    argv: tuple[str, ...] = ()

    def per_task(self) -> dict[str, dict[str, Any]]:
        """Per task: successes, trials, errored trials and the paper's AdaptPNP count."""
        out: dict[str, dict[str, Any]] = {}
        for t in self.config.tasks:
            rows = [r for r in self.trials if r["task"] == t]
            out[t] = {
                "successes": sum(1 for r in rows if r["success"]),
                "trials": len(rows),
                "errored": sum(1 for r in rows if r["infrastructure_error"]),
                "paper_adaptpnp": PAPER_TABLE_II["AdaptPNP"].get(t),
                "paper_trials": PAPER_TRIALS,
            }
        return out

    def median_episode_wall_s(self) -> float | None:
        walls = [r["wall_s"] for r in self.trials]
        return round(statistics.median(walls), 3) if walls else None

    def ok(self) -> bool:
        """Whether every trial ran (whatever its outcome)."""
        expected = len(self.config.tasks) * self.config.trials
        return len(self.trials) == expected and not any(r["infrastructure_error"] for r in self.trials)

    def to_json(self) -> dict[str, Any]:
        c = self.config
        order = {(t, c.seed_base + i): n for n, (t, i) in enumerate((t, i) for t in c.tasks for i in range(c.trials))}
        trials = sorted(self.trials, key=lambda r: order.get((r["task"], r["seed"]), len(order)))
        return {
            "command": c.command(),
            "argv": list(self.argv),
            "planner": c.planner,
            "ablation": c.ablation,
            "tasks_run": list(c.tasks),
            "trials_per_task": c.trials,
            "seed_base": c.seed_base,
            "max_replans": c.max_replans,
            "workers": c.workers,
            "machine": machine_info(),
            "started_at": self.started_at,
            "total_wall_s": round(self.total_wall_s, 3),
            "median_episode_wall_s": self.median_episode_wall_s(),
            "all_trials_ran": self.ok(),
            "tasks": self.per_task(),
            "paper_table_ii": PAPER_TABLE_II,
            "paper_table_iv": PAPER_TABLE_IV,
            "trials": trials,
        }


def machine_info() -> dict[str, Any]:
    """What the numbers were measured on."""
    return {
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "machine": platform.machine(),
    }


def progress_line(n: int, total: int, r: dict[str, Any]) -> str:
    """One line per finished trial."""
    width = len(str(total))
    if r["infrastructure_error"]:
        outcome = f"ERROR ({r['message'][:160]})"
    else:
        pe, oe = r["position_error_m"], r["orientation_error_deg"]
        parts = [f"pos {pe * 100:.1f} cm"] if pe is not None else []
        parts += [f"rot {oe:.1f} deg"] if oe is not None else []
        parts += [f"in region: {'yes' if r['in_region'] else 'no'}"] if r.get("in_region") is not None else []
        err = ", ".join(parts) or "not evaluated"
        last = r["errors"][-1]["code"] if r["errors"] else None
        outcome = f"{'success' if r['success'] else 'FAILED '} {err}, {r['replans']} replans" + (
            f", last error {last}" if last and not r["success"] else ""
        )
    return f"[{n:>{width}}/{total}] {r['task']:<12} seed {r['seed']:<6} {outcome} ({r['wall_s']:.1f} s)"


def run_trials(
    specs: Sequence[TrialSpec],
    *,
    planner: str,
    workers: int,
    artifact_dir: Path,
    on_result: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run trials over ``workers`` spawned processes (each with its own embedded stack); records as they finish."""
    if any(s.planner != planner for s in specs):
        raise BenchError(f"every trial must use the planner {planner!r} the worker processes are built with")
    artifact_dir.mkdir(parents=True, exist_ok=True)
    records: list[dict[str, Any]] = []
    if not specs:
        return records
    ctx = multiprocessing.get_context("spawn")
    n = max(1, min(workers, len(specs)))
    with ProcessPoolExecutor(
        max_workers=n, mp_context=ctx, initializer=_init_worker, initargs=(planner, str(artifact_dir))
    ) as pool:
        pending: dict[Future[dict[str, Any]], TrialSpec] = {pool.submit(_run_trial, s): s for s in specs}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    spec = pending.pop(fut)
                    try:
                        record = fut.result()
                    except Exception as exc:  # the worker process died (a crash in pybullet, out of memory, ...)
                        record = crashed_trial(spec, f"worker process failed: {type(exc).__name__}: {exc}", 0.0)
                    records.append(record)
                    if on_result is not None:
                        on_result(record)
        except BaseException:  # Ctrl-C or a failing callback: drop the trials not started, then stop
            for fut in pending:
                fut.cancel()
            raise
    return records


def run_benchmark(config: BenchConfig, *, echo: Callable[[str], None] = print) -> BenchRun:
    """Run every trial of ``config`` over ``config.workers`` spawned processes; report as they finish."""
    specs = config.trial_specs()
    run = BenchRun(config=config, started_at=datetime.now(UTC).isoformat(timespec="seconds"), argv=tuple(sys.argv[1:]))
    started = time.monotonic()

    def report(record: dict[str, Any]) -> None:
        run.trials.append(record)
        echo(progress_line(len(run.trials), len(specs), record))

    run_trials(
        specs, planner=config.planner, workers=config.workers, artifact_dir=config.out / "artifacts", on_result=report
    )
    run.total_wall_s = time.monotonic() - started
    return run


# ------------------------------------------------------------------------------ tables


def _label(task: str) -> str:
    return TASK_LABELS.get(task, task)


def _ours_name(results: dict[str, Any]) -> str:
    return f"ours: {results['planner']} planner" + (f", {results['ablation']}" if results.get("ablation") else "")


def _ours_cells(results: dict[str, Any], tasks: Sequence[str]) -> list[str]:
    per = results["tasks"]
    return [f"**{per[t]['successes']}/{per[t]['trials']}**" if t in per else "-" for t in tasks]


def _paper_line(row: str, tasks: Sequence[str]) -> str:
    paper = PAPER_TABLE_II.get(row) or PAPER_TABLE_IV.get(row) or {}
    cells = [f"{paper[t]}/{PAPER_TRIALS}" if t in paper else "-" for t in tasks]
    return f"| {row} (paper) | " + " | ".join(cells) + " |"


def results_table_markdown(results: dict[str, Any], rows: Sequence[str] = ("AdaptPNP",)) -> str:
    """Markdown table in the paper's layout: tasks as columns, the paper's ``rows`` then ours (measured)."""
    tasks = results["tasks_run"]
    head = "| | " + " | ".join(_label(t) for t in tasks) + " |"
    sep = "| --- |" + " --- |" * len(tasks)
    lines = [head, sep, *(_paper_line(row, tasks) for row in rows)]
    lines.append(f"| **{_ours_name(results)}** | " + " | ".join(_ours_cells(results, tasks)) + " |")
    return "\n".join(lines)


def combined_table_markdown(runs: Sequence[dict[str, Any]], rows: Sequence[str] = PAPER_ROWS) -> str:
    """One table for several runs (``results.json`` documents): the paper's ``rows``, then a row per run.

    The columns are every task any run ran, in the paper's order; a task a run did not run is ``-``.
    """
    order = {t: i for i, t in enumerate(TASK_ORDER)}
    tasks = sorted({t for r in runs for t in r["tasks_run"]}, key=lambda t: (order.get(t, len(order)), t))
    head = "| | " + " | ".join(_label(t) for t in tasks) + " |"
    sep = "| --- |" + " --- |" * len(tasks)
    lines = [head, sep, *(_paper_line(row, tasks) for row in rows)]
    for r in runs:
        lines.append(f"| **{_ours_name(r)}** | " + " | ".join(_ours_cells(r, tasks)) + " |")
    return "\n".join(lines)


def results_text_table(results: dict[str, Any]) -> str:
    """Plain text: per task our successes beside the paper's AdaptPNP row."""
    lines = [f"{'task':<12} {'ours':>7} {'paper AdaptPNP':>15}"]
    for t in results["tasks_run"]:
        p = results["tasks"][t]
        paper = PAPER_TABLE_II["AdaptPNP"].get(t)
        paper_text = f"{paper}/{PAPER_TRIALS}" if paper is not None else "-"
        errored = f"  ({p['errored']} errored)" if p["errored"] else ""
        lines.append(f"{t:<12} {p['successes']:>3}/{p['trials']:<3} {paper_text:>15}{errored}")
    total_s = sum(p["successes"] for p in results["tasks"].values())
    total_n = sum(p["trials"] for p in results["tasks"].values())
    lines.append(f"{'total':<12} {total_s:>3}/{total_n}")
    return "\n".join(lines)


def results_markdown(results: dict[str, Any]) -> str:
    """``results.md``: the table, the command and the timing."""
    med = results["median_episode_wall_s"]
    ablation = results.get("ablation")
    return "\n".join(
        [
            f"# Benchmark results: {results['planner']} planner" + (f", ablation {ablation}" if ablation else ""),
            "",
            results_table_markdown(results, rows=PAPER_ROWS),
            "",
            *([f"Ablation `{ablation}`: {ABLATIONS.get(ablation, '?')}.", ""] if ablation else []),
            f"Command: `{results['command']}`",
            "",
            f"Machine: {results['machine']['cpu_count']} CPUs ({results['machine']['platform']}); "
            f"{results['workers']} worker processes; started {results['started_at']}.",
            f"Total wall time {results['total_wall_s']:.1f} s; median episode wall time "
            f"{'-' if med is None else f'{med:.1f} s'}; trials ended by a system error: "
            f"{sum(p['errored'] for p in results['tasks'].values())}.",
            "",
        ]
    )


def write_results(run: BenchRun) -> dict[str, Any]:
    """Write ``results.json`` and ``results.md`` into the output directory; returns the JSON document."""
    results = run.to_json()
    out = run.config.out
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (out / "results.md").write_text(results_markdown(results))
    return results


# ------------------------------------------------------------------------------ task docs from the registry


def docstring_sections(doc: str) -> dict[str, str]:
    """A task docstring's sections: unindented heading lines, each followed by its indented body.

    The first paragraph is the summary (key ``""``). A heading's parenthesised note stays out of the key:
    ``"Randomisation (per seed, uniform)"`` is section ``"Randomisation"`` whose text starts with
    ``"(per seed, uniform)"``. Bodies are joined into one line.
    """
    sections: dict[str, list[str]] = {"": []}
    current = ""
    in_summary = True
    for line in (doc or "").strip("\n").splitlines():
        if in_summary:
            if line.strip():
                sections[""].append(line.strip())
                continue
            in_summary = False
            continue
        if line.strip() and not line[0].isspace():
            current = line.strip()
            sections.setdefault(current, [])
        elif line.strip():
            sections.setdefault(current, []).append(line.strip())
    out: dict[str, str] = {}
    for heading, body in sections.items():
        name, note = heading, ""
        if heading.endswith(")") and "(" in heading:
            name, note = heading.split("(", 1)
            note = f"({note}"
        text = " ".join(body)
        out[name.strip()] = f"{note} {text}".strip()
    return out


def task_sections(name: str) -> dict[str, str]:
    """The docstring sections of a registered task's module."""
    import importlib

    return docstring_sections(importlib.import_module(f"adaptpnp.benchmarks.{name}").__doc__ or "")


def _section(sections: dict[str, str], prefix: str) -> str:
    for key, value in sections.items():
        if key.lower().startswith(prefix.lower()):
            return value
    return ""


def tasks_markdown(names: Iterable[str] | None = None) -> str:
    """The task section of ``docs/benchmarks.md``, generated from the registry and the task docstrings."""
    from adaptpnp.benchmarks import REGISTRY

    order = {t: i for i, t in enumerate(TASK_ORDER)}
    names = sorted(names if names is not None else REGISTRY, key=lambda t: (order.get(t, len(order)), t))
    lines = [
        "| task | kind | what it is | paper AdaptPNP |",
        "| --- | --- | --- | --- |",
    ]
    for n in names:
        t = REGISTRY[n]
        paper = PAPER_TABLE_II["AdaptPNP"].get(n)
        lines.append(f"| `{n}` | {t.kind} | {t.description} | {'-' if paper is None else f'{paper}/{PAPER_TRIALS}'} |")
    missing = [t for t in TASK_ORDER if t not in REGISTRY]
    if missing:
        lines += ["", f"Not yet registered: {', '.join(f'`{t}`' for t in missing)}."]
    for n in names:
        s = task_sections(n)
        lines += ["", f"### {_label(n)} (`{n}`)", ""]
        if s.get(""):
            lines += [s[""], ""]
        for heading in ("Description", "Randomisation", "Success condition", "Deviation"):
            body = _section(s, heading)
            lines.append(f"- **{heading}**: {body or '(not stated)'}")
    return "\n".join(lines) + "\n"


def refresh_docs(path: Path = DOCS_PATH) -> bool:
    """Rewrite the generated task section of ``docs/benchmarks.md``; True when it changed."""
    text = path.read_text()
    head, rest = text.split(DOCS_BEGIN, 1)
    _, tail = rest.split(DOCS_END, 1)
    new = f"{head}{DOCS_BEGIN}{tasks_markdown()}{DOCS_END}{tail}"
    if new != text:
        path.write_text(new)
        return True
    return False


RESULTS_BEGIN = "<!-- results:begin -->\n"
RESULTS_END = "<!-- results:end -->"


def embed_results(results_json: Path, path: Path = DOCS_PATH) -> None:
    """Put a run's ``results.md`` (table, command, machine, times) into the doc's measured-results section, as is."""
    results = json.loads(Path(results_json).read_text())
    body = results_markdown(results).split("\n", 2)[2]  # without the "# Benchmark results" heading
    text = path.read_text()
    head, rest = text.split(RESULTS_BEGIN, 1)
    _, tail = rest.split(RESULTS_END, 1)
    path.write_text(f"{head}{RESULTS_BEGIN}{body.strip()}\n{RESULTS_END}{tail}")


# ------------------------------------------------------------------------------ command line


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``adaptpnp bench`` options."""
    p.add_argument("--planner", default="oracle", choices=PLANNERS, help="planner backend of every episode")
    p.add_argument("--tasks", default="all", help="'all' or a comma list of task names, e.g. box,edge")
    p.add_argument("--trials", type=int, default=10, help="trials per task (trial i uses seed seed-base + i)")
    p.add_argument("--seed-base", type=int, default=1000, help="seed of each task's first trial")
    p.add_argument("--workers", type=int, default=2, help="worker processes (each runs whole episodes)")
    p.add_argument("--out", required=True, help="directory for results.json, results.md and the artifacts")
    p.add_argument("--max-replans", type=int, default=3, help="replans allowed per episode (the paper: 3)")
    p.add_argument(
        "--ablation",
        choices=list(ABLATIONS),
        default=None,
        help="run an ablation of the paper's Table IV: "
        + "; ".join(f"'{k}': {v}" for k, v in ABLATIONS.items())
        + " (no-reflection sets --max-replans 0)",
    )


def run_command(args: argparse.Namespace) -> int:
    """``adaptpnp bench``: exit 0 when every trial ran (whatever the success rate), 2 on errors running it."""
    ablation = getattr(args, "ablation", None)
    try:
        if args.trials < 1 or args.workers < 1 or args.max_replans < 0 or args.seed_base < 0:
            raise BenchError("--trials and --workers must be at least 1, --max-replans and --seed-base at least 0")
        if ablation is not None and ablation not in ABLATIONS:
            raise BenchError(f"unknown ablation {ablation!r}; known: {', '.join(ABLATIONS) or 'none'}")
        tasks = resolve_tasks(args.tasks, args.planner)
    except BenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    config = BenchConfig(
        planner=args.planner,
        tasks=tasks,
        trials=args.trials,
        seed_base=args.seed_base,
        workers=args.workers,
        out=Path(args.out),
        max_replans=0 if ablation == "no-reflection" else args.max_replans,
        ablation=ablation,
        tasks_arg=args.tasks,
    )
    print(
        f"AdaptPNP bench: {len(tasks)} task(s) x {args.trials} trials, planner {args.planner}"
        + (f", ablation {ablation}" if ablation else "")
        + ", "
        f"seeds {args.seed_base}..{args.seed_base + args.trials - 1}, {args.workers} workers -> {config.out}",
        flush=True,
    )
    try:
        run = run_benchmark(config, echo=lambda line: print(line, flush=True))
        results = write_results(run)
    except Exception as exc:
        print(f"error: the benchmark could not run: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    print()
    print(results_text_table(results))
    med = results["median_episode_wall_s"]
    print(
        f"total wall time {results['total_wall_s']:.1f} s, median episode {med if med is not None else '-'} s; "
        f"results: {config.out / 'results.json'}, {config.out / 'results.md'}",
        flush=True,
    )
    if not run.ok():
        bad = sum(1 for r in run.trials if r["infrastructure_error"])
        print(
            f"error: {bad} trial(s) ended in a system error (internal_error, service_unavailable, invalid_request "
            "or a crash), "
            "not a task failure; see 'errors' in results.json",
            file=sys.stderr,
        )
        return 2
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m adaptpnp_cli.bench --refresh-docs`` (or the benchmark's own options)."""
    argv = sys.argv[1:] if argv is None else argv
    if argv == ["--refresh-docs"]:
        changed = refresh_docs()
        print(f"{DOCS_PATH}: {'refreshed' if changed else 'already current'}")
        return 0
    if len(argv) == 2 and argv[0] == "--embed-results":
        embed_results(Path(argv[1]))
        print(f"{DOCS_PATH}: measured results from {argv[1]}")
        return 0
    if len(argv) >= 2 and argv[0] == "--combine":
        print(combined_table_markdown([json.loads(Path(a).read_text()) for a in argv[1:]]))
        return 0
    p = argparse.ArgumentParser(prog="adaptpnp bench", description=__doc__.split("\n\n")[0])
    add_arguments(p)
    args = p.parse_args(argv)
    return run_command(args)


if __name__ == "__main__":
    sys.exit(main())
