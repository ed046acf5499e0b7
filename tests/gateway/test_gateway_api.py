"""The gateway's HTTP API: task creation, Idempotency-Key, bad input, SSE, benchmarks, health."""

from __future__ import annotations

import json
import threading
import time

import pytest
from gateway_fakes import ScriptedPlannerClient, scene_dict

from adaptpnp.contracts import Status


def body(spec: dict | None = None, **extra) -> dict:
    return {"instruction": "align the box with the target", "scene": {"spec": spec or scene_dict()}, **extra}


def parse_sse(text: str) -> list[dict]:
    events = []
    for block in text.strip().split("\n\n"):
        fields = {}
        for line in block.splitlines():
            if line.startswith(":"):
                continue
            key, _, value = line.partition(": ")
            fields[key] = value
        if fields:
            events.append(fields)
    return events


def test_post_benchmark_task_answers_202_and_records_task_and_first_job(harness_factory) -> None:
    h = harness_factory()
    answer = h.http.post("/v1/tasks", json={"instruction": "push the box", "scene": {"benchmark": "box", "seed": 3}})
    assert answer.status_code == 202, answer.text
    task_id = answer.json()["task_id"]
    assert answer.headers["location"] == f"/v1/tasks/{task_id}"
    task = h.http.get(f"/v1/tasks/{task_id}").json()
    assert task["status"] == "queued" and task["benchmark"] == "box" and task["seed"] == 3
    assert task["scene_source"] == "benchmark" and task["options"]["max_replans"] == 3
    (job,) = h.http.get(f"/v1/tasks/{task_id}/jobs").json()["jobs"]
    assert (job["kind"], job["attempt"], job["parent_id"], job["status"], job["task_id"]) == (
        "plan",
        0,
        None,
        "queued",
        task_id,
    )
    assert h.queue.pending() == [job["id"]]
    from adaptpnp import benchmarks

    assert h.store.get_scene(task_id) == benchmarks.get("box").make_scene(3)


def test_unknown_task_is_a_404_problem(harness_factory) -> None:
    h = harness_factory()
    for path in ["/v1/tasks/nope", "/v1/tasks/nope/jobs", "/v1/tasks/nope/events"]:
        answer = h.http.get(path)
        assert answer.status_code == 404
        assert answer.json()["code"] == "invalid_request" and "no task 'nope'" in answer.json()["detail"]
    assert h.http.post("/v1/tasks/nope/cancel").status_code == 404


def test_idempotency_key_same_body_same_task(harness_factory) -> None:
    h = harness_factory()
    headers = {"Idempotency-Key": "order-42"}
    first = h.http.post("/v1/tasks", json=body(), headers=headers)
    keys = h.keys()
    again = h.http.post("/v1/tasks", json=body(), headers=headers)
    assert first.status_code == again.status_code == 202
    assert again.json() == first.json() and again.headers["idempotent-replayed"] == "true"
    assert h.keys() == keys
    assert len(h.queue.pending()) == 1  # the replay enqueued nothing


def test_idempotency_key_different_body_is_409_and_writes_nothing(harness_factory) -> None:
    h = harness_factory()
    headers = {"Idempotency-Key": "order-42"}
    first = h.http.post("/v1/tasks", json=body(), headers=headers)
    keys = h.keys()
    other = h.http.post("/v1/tasks", json=body(options={"max_replans": 1}), headers=headers)
    assert other.status_code == 409
    assert first.json()["task_id"] in other.json()["detail"] and "new key" in other.json()["detail"]
    assert h.keys() == keys
    # without a key, the same body makes a second task
    assert h.http.post("/v1/tasks", json=body()).json() != first.json()


def _nan_body() -> str:
    text = json.dumps(body())
    return text.replace('"mass": 0.5', '"mass": NaN')


BAD_BODIES = {
    "unknown benchmark": (
        {"instruction": "x", "scene": {"benchmark": "no_such_task", "seed": 0}},
        404,
        ["no_such_task", "box"],
    ),
    "zero quaternion": (
        body(scene_dict(target={"object": "box", "pose": {"position": [0.5, 0, 0.03], "orientation": [0, 0, 0, 0]}})),
        422,
        ["zero norm"],
    ),
    "negative size": (
        body(
            scene_dict(
                objects=[
                    {
                        "name": "box",
                        "size": [0.2, -0.1, 0.06],
                        "pose": {"position": [0.5, 0, 0.03]},
                        "mass": 0.5,
                    }
                ]
            )
        ),
        422,
        ["size", "greater than 0"],
    ),
    "object inside the table": (
        body(
            scene_dict(
                objects=[{"name": "box", "size": [0.2, 0.1, 0.06], "pose": {"position": [0.5, 0, 0.0]}, "mass": 0.5}]
            )
        ),
        422,
        ["into the table"],
    ),
    "unknown target object": (
        body(scene_dict(target={"object": "ghost", "pose": {"position": [0.5, 0, 0.03]}})),
        422,
        ["ghost"],
    ),
    "no scene": ({"instruction": "x"}, 422, ["scene"]),
}


@pytest.mark.parametrize("case", sorted(BAD_BODIES))
def test_bad_input_is_a_4xx_with_a_clear_message_and_writes_nothing(harness_factory, case: str) -> None:
    h = harness_factory()
    payload, status, words = BAD_BODIES[case]
    answer = h.http.post("/v1/tasks", json=payload)
    assert answer.status_code == status, answer.text
    problem = answer.json()
    assert problem["code"] == "invalid_request"
    for word in words:
        assert word in problem["detail"], (word, problem)
    assert "BenchmarkScene" not in json.dumps(problem)  # only the errors of the form that was sent
    assert h.keys() == set()
    assert h.queue.pending() == []


def test_nan_is_rejected_and_writes_nothing(harness_factory) -> None:
    h = harness_factory()
    answer = h.http.post("/v1/tasks", content=_nan_body(), headers={"content-type": "application/json"})
    assert answer.status_code == 422
    assert "mass" in answer.json()["detail"] and "finite" in answer.json()["detail"]
    assert h.keys() == set()


def test_oversized_body_is_413_and_writes_nothing(harness_factory) -> None:
    h = harness_factory(max_body=4096)
    big = body()
    big["instruction"] = "x" * 1900
    big["scene"]["spec"]["fixtures"] = [
        {"name": f"wall{i}", "size": [0.01, 0.01, 0.01], "pose": {"position": [5.0 + i, 5.0, 0.5]}} for i in range(30)
    ]
    answer = h.http.post("/v1/tasks", json=big)
    assert answer.status_code == 413
    assert "exceeds 4096 bytes" in answer.json()["detail"]
    assert h.keys() == set()


def test_bad_idempotency_key_is_rejected(harness_factory) -> None:
    h = harness_factory()
    answer = h.http.post("/v1/tasks", json=body(), headers={"Idempotency-Key": "has space"})
    assert answer.status_code == 422 and "Idempotency-Key" in answer.json()["detail"]
    assert h.keys() == set()


def test_sse_replays_all_events_and_ends_when_the_task_is_terminal(harness_factory) -> None:
    h = harness_factory()
    task_id = h.run()
    answer = h.http.get(f"/v1/tasks/{task_id}/events")
    assert answer.status_code == 200 and answer.headers["content-type"].startswith("text/event-stream")
    events = parse_sse(answer.text)
    stored = h.store.read_events(task_id)
    assert [e["id"] for e in events] == [e.id for e in stored]
    assert [e["event"] for e in events] == [e.type for e in stored]
    assert events[-1]["event"] == "task.succeeded"
    assert json.loads(events[-1]["data"])["data"]["result"]["success"] is True
    assert {"job.queued", "job.started", "job.succeeded", "task.running", "task.progress"} <= {
        e["event"] for e in events
    }


def test_sse_resumes_after_last_event_id(harness_factory) -> None:
    h = harness_factory()
    task_id = h.run()
    stored = h.store.read_events(task_id)
    answer = h.http.get(f"/v1/tasks/{task_id}/events", headers={"Last-Event-ID": stored[4].id})
    assert [e["id"] for e in parse_sse(answer.text)] == [e.id for e in stored[5:]]
    # resuming after the terminal event gives an empty stream that still ends
    answer = h.http.get(f"/v1/tasks/{task_id}/events", headers={"Last-Event-ID": stored[-1].id})
    assert answer.status_code == 200 and parse_sse(answer.text) == []
    bad = h.http.get(f"/v1/tasks/{task_id}/events", headers={"Last-Event-ID": "yesterday"})
    assert bad.status_code == 422 and "Last-Event-ID" in bad.json()["detail"]


def test_sse_follows_a_running_task_live_until_it_ends(harness_factory) -> None:
    h = harness_factory()
    task_id = h.submit()
    seen: list[tuple[float, str]] = []

    def drain_later() -> None:
        time.sleep(0.5)
        h.queue.drain()

    worker = threading.Thread(target=drain_later)
    started = time.monotonic()
    worker.start()
    with h.http.stream("GET", f"/v1/tasks/{task_id}/events") as stream:
        for line in stream.iter_lines():
            if line.startswith("event: "):
                seen.append((time.monotonic() - started, line[7:]))
    worker.join()
    types = [t for _, t in seen]
    assert types[:2] == ["task.queued", "job.queued"] and types[-1] == "task.succeeded"
    assert seen[0][0] < 0.5 <= seen[-1][0]  # replayed at once, the rest arrived live
    assert h.store.require_task(task_id).status is Status.succeeded


def test_sse_sends_heartbeats_while_idle(harness_factory) -> None:
    h = harness_factory()
    h.settings.sse_heartbeat_s = 0.2
    task_id = h.submit()
    threading.Timer(1.0, h.queue.drain).start()
    with h.http.stream("GET", f"/v1/tasks/{task_id}/events") as stream:
        text = "".join(stream.iter_text())
    assert ": heartbeat" in text and "event: task.succeeded" in text


def test_benchmarks_are_listed(harness_factory) -> None:
    h = harness_factory()
    answer = h.http.get("/v1/benchmarks")
    assert answer.status_code == 200
    names = [b["name"] for b in answer.json()["benchmarks"]]
    assert "box" in names
    box = next(b for b in answer.json()["benchmarks"] if b["name"] == "box")
    assert box["instruction"] and box["description"]


def test_healthz_and_readyz(harness_factory) -> None:
    h = harness_factory()
    assert h.http.get("/healthz").json()["status"] == "ok"
    ready = h.http.get("/readyz")
    assert ready.status_code == 200
    assert ready.json()["checks"] == {"redis": "ok", "planner": "ok", "twin": "ok", "executor": "ok"}


def test_readyz_is_503_naming_what_is_down(harness_factory) -> None:
    h = harness_factory(planner=ScriptedPlannerClient(down=True))
    ready = h.http.get("/readyz")
    assert ready.status_code == 503
    health = ready.json()
    assert health["status"] == "unavailable" and health["checks"]["redis"] == "ok"
    assert health["checks"]["planner"].startswith("unavailable: cannot reach the planner")


def test_openapi_carries_the_scene_spec_schema(harness_factory) -> None:
    spec = harness_factory().app.openapi()
    schemas = spec["components"]["schemas"]
    assert {"SceneSpec", "TaskCreate", "Task", "Job", "JobList", "Problem"} <= set(schemas)
    ops = {op["operationId"] for path in spec["paths"].values() for op in path.values()}
    assert {"create_task", "get_task", "list_jobs", "task_events", "list_benchmarks", "healthz", "readyz"} <= ops
    assert "text/event-stream" in spec["paths"]["/v1/tasks/{task_id}/events"]["get"]["responses"]["200"]["content"]
