"""``adaptpnp bench`` and ``python -m adaptpnp_cli.bench``: the command line over the runner and the reports."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from adaptpnp_cli.bench.paper import ABLATIONS
from adaptpnp_cli.bench.reports import combined_table_markdown, results_text_table, write_results
from adaptpnp_cli.bench.runner import (
    METHODS,
    PLANNERS,
    RECORD_ENV,
    BenchConfig,
    BenchError,
    resolve_tasks,
    run_benchmark,
)
from adaptpnp_cli.bench.task_docs import DOCS_PATH, embed_results, refresh_docs

# ------------------------------------------------------------------------------ command line


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``adaptpnp bench`` options."""
    p.add_argument("--planner", default="oracle", choices=PLANNERS, help="planner backend of every episode")
    p.add_argument(
        "--method",
        default="adaptpnp",
        choices=METHODS,
        help="'adaptpnp' (the full loop), 'mppi' (the MPC baseline: pokes optimised against the twin, no planner; "
        "MPPI_* settings) or 'keypoint' (the MOKA-style baseline: keypoint sub-goals, no reflection); "
        "see docs/baselines.md",
    )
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
    p.add_argument(
        "--family",
        default=None,
        metavar="TASK",
        help="run generated variants of TASK (its task family, docs/scenes.md) as custom scenes instead of --tasks",
    )
    p.add_argument(
        "--variants", type=int, default=None, help="with --family: variants to run (variant i has seed seed-base + i)"
    )
    p.add_argument(
        "--spec",
        default=None,
        metavar="FILE",
        help="run this scene spec file (a spec or a POST /v1/tasks body) --trials times, options.seed = seed-base + i",
    )
    p.add_argument(
        "--record",
        action="store_true",
        help="write a Rerun recording (task.rrd) of every trial into its artifact folder (needs the rerun extra)",
    )


def run_command(args: argparse.Namespace) -> int:
    """``adaptpnp bench``: exit 0 when every trial ran (whatever the success rate), 2 on errors running it."""
    ablation = getattr(args, "ablation", None)
    method = getattr(args, "method", "adaptpnp")
    try:
        if method != "adaptpnp" and ablation is not None:
            raise BenchError(f"--ablation applies to the full loop only, not to --method {method}")
        if args.trials < 1 or args.workers < 1 or args.max_replans < 0 or args.seed_base < 0:
            raise BenchError("--trials and --workers must be at least 1, --max-replans and --seed-base at least 0")
        if ablation is not None and ablation not in ABLATIONS:
            raise BenchError(f"unknown ablation {ablation!r}; known: {', '.join(ABLATIONS) or 'none'}")
        scene_form, spec_file, trials = "benchmark", None, args.trials
        if getattr(args, "family", None) and getattr(args, "spec", None):
            raise BenchError("give --family or --spec, not both")
        if getattr(args, "family", None):
            from adaptpnp.benchmarks.families import family_names

            if args.family not in family_names():
                raise BenchError(f"no family {args.family!r}; families: {', '.join(family_names())}")
            tasks, scene_form, trials = (args.family,), "family", args.variants or args.trials
            if trials < 1:
                raise BenchError("--variants must be at least 1")
        elif getattr(args, "spec", None):
            from adaptpnp_cli.spec_file import SpecFileError, load_spec_file

            try:
                tasks, scene_form = (load_spec_file(args.spec)[0].name,), "file"
            except SpecFileError as exc:
                raise BenchError(str(exc)) from None
            spec_file = str(Path(args.spec).resolve())
        else:
            tasks = resolve_tasks(args.tasks, args.planner)
    except BenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if getattr(args, "record", False):
        os.environ[RECORD_ENV] = "1"  # read by task_body in the spawned worker processes
    config = BenchConfig(
        planner=args.planner,
        tasks=tasks,
        trials=trials,
        seed_base=args.seed_base,
        workers=args.workers,
        out=Path(args.out),
        max_replans=0 if ablation == "no-reflection" or method != "adaptpnp" else args.max_replans,
        ablation=ablation,
        tasks_arg=args.tasks,
        scene_form=scene_form,
        spec_file=spec_file,
        method=method,
    )
    print(
        f"AdaptPNP bench: {len(tasks)} task(s) x {trials} trials ({scene_form} scenes)"
        + ("" if method == "mppi" else f", planner {args.planner}")  # MPPI plans nothing
        + (f", method {method}" if method != "adaptpnp" else "")
        + (f", ablation {ablation}" if ablation else "")
        + ", "
        f"seeds {args.seed_base}..{args.seed_base + trials - 1}, {args.workers} workers -> {config.out}",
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
    p = argparse.ArgumentParser(
        prog="adaptpnp bench", description="Run benchmark episodes and compare them with the paper."
    )
    add_arguments(p)
    args = p.parse_args(argv)
    return run_command(args)
