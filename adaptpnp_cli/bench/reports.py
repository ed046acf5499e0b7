"""Benchmark reports: the results tables (text and markdown, the paper's rows beside ours) and the files.

``results.json`` holds per task ``successes`` and ``trials`` and every trial's record; ``results.md`` the same
table in markdown with the command, the machine and the times.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

from adaptpnp_cli.bench.paper import (
    ABLATIONS,
    METHOD_LABELS,
    METHOD_PAPER_ROWS,
    PAPER_ROWS,
    PAPER_TABLE_II,
    PAPER_TABLE_IV,
    PAPER_TRIALS,
    TASK_LABELS,
    TASK_ORDER,
)
from adaptpnp_cli.bench.runner import BenchRun

# ------------------------------------------------------------------------------ tables


def label(task: str) -> str:
    return TASK_LABELS.get(task, task)


def _ours_name(results: dict[str, Any]) -> str:
    method = results.get("method") or "adaptpnp"
    if method == "mppi":  # no planner in the loop
        return "measured: MPPI"
    head = "ours:" if method == "adaptpnp" else f"measured: {METHOD_LABELS.get(method, method)},"
    return f"{head} {results['planner']} planner" + (f", {results['ablation']}" if results.get("ablation") else "")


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
    head = "| | " + " | ".join(label(t) for t in tasks) + " |"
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
    head = "| | " + " | ".join(label(t) for t in tasks) + " |"
    sep = "| --- |" + " --- |" * len(tasks)
    lines = [head, sep, *(_paper_line(row, tasks) for row in rows)]
    for r in runs:
        lines.append(f"| **{_ours_name(r)}** | " + " | ".join(_ours_cells(r, tasks)) + " |")
    return "\n".join(lines)


def results_text_table(results: dict[str, Any]) -> str:
    """Plain text: per task our successes beside the paper's AdaptPNP row."""
    row = METHOD_PAPER_ROWS.get(results.get("method") or "adaptpnp", "AdaptPNP")
    lines = [f"{'task':<12} {'ours':>7} {'paper ' + row:>15}"]
    for t in results["tasks_run"]:
        p = results["tasks"][t]
        paper = PAPER_TABLE_II[row].get(t)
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
            f"# Benchmark results: {results['planner']} planner" + (f", ablation {ablation}" if ablation else "")
            if (results.get("method") or "adaptpnp") == "adaptpnp"
            else f"# Benchmark results: {_ours_name(results).removeprefix('measured: ')}",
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
