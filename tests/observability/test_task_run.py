"""One Box task through the embedded stack, watched from outside: ``/metrics`` of every service and the log lines.

The four apps are the real ones over in-process HTTP; the counters of the task, its jobs and its planner
calls must move by what the task did, every service's ``/metrics`` must parse with prometheus_client's own
parser, and every JSON log line of the task's run must carry its ``task_id``.
"""

from __future__ import annotations

import io
import json
import logging
from collections.abc import Iterator
from typing import Any

import pytest
from prometheus_client.parser import text_string_to_metric_families

from adaptpnp_cli.embedded import EmbeddedStack
from services.common.logging import LogSettings, configure_logging

pytestmark = pytest.mark.slow


def samples(text: str) -> dict[tuple[str, tuple[tuple[str, str], ...]], float]:
    """Every sample of a /metrics answer, keyed by (name, sorted labels); parsing fails loudly on bad syntax."""
    out = {}
    for family in text_string_to_metric_families(text):
        for s in family.samples:
            out[(s.name, tuple(sorted(s.labels.items())))] = s.value
    return out


def total(values: dict[tuple[str, tuple[tuple[str, str], ...]], float], name: str, **labels: str) -> float:
    """Sum of the samples of ``name`` whose labels include ``labels``."""
    return sum(v for (n, lab), v in values.items() if n == name and labels.items() <= dict(lab).items())


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    root = logging.getLogger()
    saved = (list(root.handlers), root.level)
    buf = io.StringIO()
    configure_logging("test", LogSettings(format="json", level="DEBUG"), stream=buf)
    with EmbeddedStack(tmp_path_factory.mktemp("obs") / "artifacts") as stack:
        before = samples(stack.http.get("/metrics").text)
        task_id = stack.submit({"instruction": "push the box onto the target", "scene": {"benchmark": "box"}})
        start = buf.tell()
        task = stack.run(task_id)
        lines = buf.getvalue()[start:].splitlines()
        apps = {
            "gateway": stack.http,
            **{name: stack.clients.__dict__[name]._client for name in ("planner", "twin", "executor")},
        }
        after = {}
        for name, client in apps.items():
            base = "" if name == "gateway" else getattr(stack.clients, name).base_url
            r = client.get(f"{base}/metrics")
            assert r.status_code == 200, (name, r.status_code, r.text[:200])
            assert r.headers["content-type"].startswith("text/plain"), r.headers["content-type"]
            after[name] = r.text
        yield {"task": task, "jobs": stack.jobs(task_id), "before": before, "after": after, "lines": lines}
    root.handlers[:] = saved[0]  # leave logging as the other tests expect it
    root.setLevel(saved[1])


def test_every_service_metrics_parse_and_count_their_own_requests(run: dict[str, Any]) -> None:
    for name, text in run["after"].items():
        values = samples(text)
        assert total(values, "adaptpnp_http_requests_total", service=name) > 0, name
    gw = samples(run["after"]["gateway"])
    # the route template, not the raw path with the task id
    assert total(gw, "adaptpnp_http_requests_total", service="gateway", route="/v1/tasks/{task_id}") > 0
    assert not [k for k in gw if run["task"].id in str(k)]
    ex = samples(run["after"]["executor"])
    assert total(ex, "adaptpnp_http_request_duration_seconds_count", service="executor") > 0


def test_task_job_and_vlm_counters_move_by_what_the_task_did(run: dict[str, Any]) -> None:
    task, jobs, before = run["task"], run["jobs"], run["before"]
    after = samples(run["after"]["gateway"])

    def delta(name: str, **labels: str) -> float:
        return total(after, name, **labels) - total(before, name, **labels)

    assert task.status.value == "succeeded", task
    assert delta("adaptpnp_tasks_finished_total", status="succeeded") == 1
    assert delta("adaptpnp_task_replans_count") == 1
    assert delta("adaptpnp_task_replans_sum") == task.result.replans
    for kind in {j.kind.value for j in jobs}:
        n = sum(1 for j in jobs if j.kind.value == kind)
        assert delta("adaptpnp_jobs_finished_total", kind=kind) == n, kind
        assert delta("adaptpnp_job_duration_seconds_count", kind=kind) == n, kind
        assert delta("adaptpnp_job_queue_wait_seconds_count", kind=kind) == n, kind
    failed = [j for j in jobs if j.error is not None]
    for j in failed:
        assert delta("adaptpnp_jobs_finished_total", kind=j.kind.value, error_code=j.error.code.value) >= 1
    planner_jobs = sum(1 for j in jobs if j.kind.value in ("plan", "reflect", "select"))
    assert delta("adaptpnp_vlm_calls_total", backend="offline", outcome="ok") >= planner_jobs
    assert delta("adaptpnp_twin_candidates_evaluated_total") >= task.options.n_candidates
    assert delta("adaptpnp_twin_sample_seconds_total") > 0


def test_every_log_line_of_the_run_carries_the_task_id(run: dict[str, Any]) -> None:
    lines = [json.loads(line) for line in run["lines"]]
    assert len(lines) >= len(run["jobs"]), "the run logged less than one line per job"
    missing = [line for line in lines if line.get("task_id") != run["task"].id]
    assert not missing, missing[:5]
    job_lines = [line for line in lines if line.get("logger") == "adaptpnp.gateway.loop" and "kind" in line]
    assert {line["job_id"] for line in job_lines} == {j.id for j in run["jobs"]}
    assert all("attempt" in line for line in job_lines)
    # the services' own lines (over HTTP, in other threads) got the ids from the request headers
    assert any(line.get("job_id") and line["logger"] != "adaptpnp.gateway.loop" for line in lines)
