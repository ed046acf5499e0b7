"""Run benchmark trials: each one a full episode through the embedded stack, over spawned worker processes.

Trials run in a pool of worker processes started with the ``spawn`` context (pybullet state must never cross
a fork); each process builds its :class:`adaptpnp_cli.embedded.EmbeddedStack` once and reuses it for all the
trials it is handed. Trial ``i`` of a task uses seed ``seed_base + i``. :func:`task_body` is the one place
that turns a trial (and its ablation) into a task request.
"""

from __future__ import annotations

import multiprocessing
import os
import platform
import shlex
import statistics
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from adaptpnp.errors import INFRASTRUCTURE
from adaptpnp_cli.bench.paper import ABLATIONS, PAPER_TABLE_II, PAPER_TABLE_IV, PAPER_TRIALS, TASK_ORDER
from adaptpnp_cli.progress import Progress

#: Planner backends the benchmark can use.
PLANNERS: tuple[str, ...] = ("oracle", "offline", "openai")
#: Methods the benchmark can run: the full loop, the MPPI baseline (the paper's MPC row) and the keypoint baseline
#: (its MOKA row); see docs/baselines.md.
METHODS: tuple[str, ...] = ("adaptpnp", "mppi", "keypoint")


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
    spec_file: str | None = None  # scene_form "file": the spec file of every trial
    method: str = "adaptpnp"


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
    scene_form: str = "benchmark"  # "family": task variants (--family); "file": a spec file (--spec)
    spec_file: str | None = None
    method: str = "adaptpnp"

    def command(self) -> str:
        """The ``adaptpnp bench`` command line that runs this configuration."""
        parts = ["adaptpnp", "bench", "--planner", self.planner, "--tasks", self.tasks_arg or ",".join(self.tasks)]
        if self.method != "adaptpnp":
            parts += ["--method", self.method]
        parts += ["--trials", str(self.trials), "--seed-base", str(self.seed_base), "--workers", str(self.workers)]
        parts += ["--out", str(self.out), "--max-replans", str(self.max_replans)]
        if self.ablation is not None:
            parts += ["--ablation", self.ablation]
        if self.scene_form in ("family", "file"):
            i = parts.index("--tasks")
            parts[i : i + 2] = (
                ["--family", self.tasks[0]] if self.scene_form == "family" else ["--spec", str(self.spec_file)]
            )
            if self.scene_form == "family":
                parts[parts.index("--trials")] = "--variants"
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
                scene_form=self.scene_form,
                spec_file=self.spec_file,
                method=self.method,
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
        missing = [t for t in tasks if REGISTRY[t].oracle_plan is None]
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


#: Set to 1 by ``adaptpnp bench --record``: every trial's task gets ``options.record`` (a Rerun recording).
RECORD_ENV = "ADAPTPNP_BENCH_RECORD"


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
    elif spec.scene_form == "family":
        from adaptpnp.benchmarks.families import make_variant

        scene = {"spec": make_variant(spec.task, spec.seed).model_dump(mode="json")}
    elif spec.scene_form == "file":
        from adaptpnp_cli.spec_file import load_spec_file

        scene = {"spec": load_spec_file(str(spec.spec_file))[0].model_dump(mode="json")}
    else:
        raise BenchError(f"unknown scene form {spec.scene_form!r}; use 'benchmark' or 'custom'")
    options: dict[str, Any] = {"max_replans": spec.max_replans, "seed": spec.seed}
    if os.environ.get(RECORD_ENV) == "1":  # `adaptpnp bench --record`
        options["record"] = True
    if spec.ablation == "no-reflection":
        options["max_replans"] = 0
    elif spec.ablation == "no-pose":
        options["subgoals"] = "keypoint"
    if spec.method == "keypoint":
        from adaptpnp_cli.baselines.keypoint import keypoint_options

        options = keypoint_options(options)
    return {"instruction": instruction, "scene": scene, "options": options}


def _init_worker(planner: str, artifact_dir: str) -> None:
    """Pool initializer: this process's own embedded stack (its own pybullet clients), reused by every trial."""
    global _STACK, _STACK_PLANNER
    import logging

    from adaptpnp_cli.embedded import EmbeddedStack

    logging.basicConfig(level=logging.WARNING)
    _STACK = EmbeddedStack(Path(artifact_dir), planner_backend=planner)
    _STACK_PLANNER = planner


def usage_sum(rows: list[dict[str, Any]]) -> dict[str, int] | None:
    """The model usage (requests, prompt/completion tokens, images) summed over trial records; None without any."""
    total: dict[str, int] = {}
    for r in rows:
        for k, v in (r.get("model_usage") or {}).items():
            total[k] = total.get(k, 0) + int(v)
    return total or None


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


def trial_instruction(spec: TrialSpec) -> str:
    """The trial's instruction: the task's own, or for a spec file the file's (else one made from its target)."""
    from adaptpnp.benchmarks import get

    if spec.scene_form == "file":
        from adaptpnp_cli.spec_file import default_instruction, load_spec_file

        scene, instruction, _ = load_spec_file(str(spec.spec_file))
        return instruction or default_instruction(scene)
    return get(spec.task).instruction


def run_trial_on(stack: Any, spec: TrialSpec) -> dict[str, Any]:
    """Run one trial as a full episode on an embedded stack; the trial's record for ``results.json``."""
    started = time.monotonic()
    body = task_body(spec, trial_instruction(spec))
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
        "model_usage": result.usage.model_dump() if result is not None and result.usage is not None else None,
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
        if spec.method == "mppi":
            from adaptpnp_cli.baselines.bench import run_mppi_trial

            return run_mppi_trial(_STACK, spec)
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
                "model_usage": usage_sum(rows),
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
            "method": c.method,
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

    bar = Progress(len(specs), "trials", echo=echo).start()  # a bar with an ETA on a terminal, else plain lines

    def report(record: dict[str, Any]) -> None:
        run.trials.append(record)
        bar.advance(progress_line(len(run.trials), len(specs), record))

    run_trials(
        specs, planner=config.planner, workers=config.workers, artifact_dir=config.out / "artifacts", on_result=report
    )
    bar.close()
    run.total_wall_s = time.monotonic() - started
    return run
