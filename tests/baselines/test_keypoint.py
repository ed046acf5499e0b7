"""The keypoint baseline: keypoint sub-goals and no reflection in the request, and one real trial on Box."""

from __future__ import annotations

from pathlib import Path

from adaptpnp_cli.bench.runner import TrialSpec, run_trial_on, task_body
from adaptpnp_cli.embedded import EmbeddedStack


def test_the_keypoint_method_asks_for_keypoint_subgoals_and_no_replans() -> None:
    body = task_body(TrialSpec(task="box", seed=2000, max_replans=3, method="keypoint"), "align the box")
    assert body["options"]["subgoals"] == "keypoint" and body["options"]["max_replans"] == 0
    ablation = task_body(TrialSpec(task="box", seed=2000, max_replans=3, ablation="no-pose"), "align the box")
    assert ablation["options"]["subgoals"] == "keypoint" and ablation["options"]["max_replans"] == 3  # it reflects


def test_a_keypoint_trial_runs_without_twin_sampling(tmp_path: Path) -> None:
    with EmbeddedStack(tmp_path, planner_backend="offline") as stack:
        record = run_trial_on(stack, TrialSpec(task="box", seed=2000, planner="offline", method="keypoint"))
        kinds = [job.kind.value for job in stack.jobs(record["task_id"])]
    assert not record["infrastructure_error"], record["message"]
    assert record["max_replans"] == 0 and record["replans"] == 0
    assert "select" not in kinds  # no rendered candidates to choose from
    assert kinds.count("plan") == 1  # the first plan's outcome is final: no replan after the reflect job
