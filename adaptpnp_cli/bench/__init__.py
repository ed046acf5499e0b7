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

The package: :mod:`.paper` (the paper's tables as data), :mod:`.runner` (trials over worker processes),
:mod:`.reports` (tables and results files), :mod:`.task_docs` (``docs/benchmarks.md``), :mod:`.cli`.
"""

from adaptpnp_cli.bench.cli import add_arguments, main, run_command
from adaptpnp_cli.bench.paper import (
    ABLATION_PAPER_ROWS,
    ABLATIONS,
    PAPER_ROWS,
    PAPER_TABLE_II,
    PAPER_TABLE_IV,
    PAPER_TRIALS,
    TASK_LABELS,
    TASK_ORDER,
)
from adaptpnp_cli.bench.reports import (
    combined_table_markdown,
    results_markdown,
    results_table_markdown,
    results_text_table,
    write_results,
)
from adaptpnp_cli.bench.runner import (
    PLANNERS,
    BenchConfig,
    BenchError,
    BenchRun,
    TrialSpec,
    crashed_trial,
    resolve_tasks,
    run_benchmark,
    run_trial_on,
    run_trials,
    task_body,
    trial_errors,
)
from adaptpnp_cli.bench.task_docs import (
    DOCS_BEGIN,
    DOCS_END,
    DOCS_PATH,
    REQUIRED_SECTIONS,
    RESULTS_BEGIN,
    RESULTS_END,
    docstring_sections,
    embed_results,
    refresh_docs,
    task_sections,
    tasks_markdown,
)

__all__ = [
    "ABLATIONS",
    "ABLATION_PAPER_ROWS",
    "DOCS_BEGIN",
    "DOCS_END",
    "DOCS_PATH",
    "PAPER_ROWS",
    "PAPER_TABLE_II",
    "PAPER_TABLE_IV",
    "PAPER_TRIALS",
    "PLANNERS",
    "REQUIRED_SECTIONS",
    "RESULTS_BEGIN",
    "RESULTS_END",
    "TASK_LABELS",
    "TASK_ORDER",
    "BenchConfig",
    "BenchError",
    "BenchRun",
    "TrialSpec",
    "add_arguments",
    "combined_table_markdown",
    "crashed_trial",
    "docstring_sections",
    "embed_results",
    "main",
    "refresh_docs",
    "resolve_tasks",
    "results_markdown",
    "results_table_markdown",
    "results_text_table",
    "run_benchmark",
    "run_command",
    "run_trial_on",
    "run_trials",
    "task_body",
    "task_sections",
    "tasks_markdown",
    "trial_errors",
    "write_results",
]
