"""Embedded mode: all four services in one process, the same code as the distributed stack.

The gateway, planner, twin and executor apps are the real FastAPI apps; the gateway's clients
reach the others over in-process HTTP transports (no sockets). Records live in an in-memory
Redis (``fakeredis``: the gateway's one store code path, without a server) and jobs run inline
in the caller's thread, one at a time, in queue order. ``adaptpnp demo`` is a thin wrapper.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import fakeredis
import httpx

from adaptpnp.contracts import Event, Job, JobKind, Task, TaskCreate
from adaptpnp.errors import INFRASTRUCTURE
from services.common.clients import Clients
from services.common.transport import InProcessTransport


class EmbeddedStack:
    """The whole system in this process. Use as a context manager."""

    def __init__(self, artifact_dir: Path, *, planner_backend: str = "offline") -> None:
        from services.executor.app import create_app as executor_app
        from services.executor.settings import ExecutorSettings
        from services.gateway.app import create_app as gateway_app
        from services.gateway.queue import InlineQueue
        from services.gateway.settings import GatewaySettings
        from services.planner.app import create_app as planner_app
        from services.planner.settings import PlannerSettings
        from services.twin.app import create_app as twin_app
        from services.twin.settings import TwinSettings

        self.artifact_dir = Path(artifact_dir)
        self._transports = {
            "planner": InProcessTransport(planner_app(PlannerSettings(backend=planner_backend))).start(),
            "twin": InProcessTransport(twin_app(TwinSettings(mode="inline"))).start(),
            "executor": InProcessTransport(executor_app(ExecutorSettings())).start(),
        }
        self.clients = Clients.from_urls(
            "http://planner.embedded", "http://twin.embedded", "http://executor.embedded", transports=self._transports
        )
        self.queue = InlineQueue()
        # no socket, no API keys: the embedded gateway answers only this process (GATEWAY_API_KEYS is ignored)
        settings = GatewaySettings(
            artifact_dir=str(self.artifact_dir),
            key_prefix="embedded",
            host="127.0.0.1",
            api_keys="",
            api_keys_file=None,
        )
        self.gateway_app = gateway_app(settings, redis=fakeredis.FakeRedis(), queue=self.queue, clients=self.clients)
        self._gateway_transport = InProcessTransport(self.gateway_app).start()
        self.http = httpx.Client(transport=self._gateway_transport, base_url="http://gateway.embedded", timeout=600)
        self.store = self.gateway_app.state.store

    def submit(self, body: TaskCreate | dict[str, Any]) -> str:
        """``POST /v1/tasks``; returns the task id (raises with the Problem detail on a 4xx)."""
        payload = body.model_dump(mode="json") if isinstance(body, TaskCreate) else body
        r = self.http.post("/v1/tasks", json=payload)
        if r.status_code != 202:
            raise ValueError(f"the gateway refused the task ({r.status_code}): {r.json().get('detail', r.text)}")
        return str(r.json()["task_id"])

    def run(self, task_id: str, on_event: Callable[[Event], None] | None = None) -> Task:
        """Run queued jobs one by one until the queue is empty, reporting each new event."""
        from services.common.logging import bind

        with bind(task_id=task_id):  # the lines logged here (the gateway calls' too) carry the task id
            return self._run(task_id, on_event)

    def _run(self, task_id: str, on_event: Callable[[Event], None] | None) -> Task:
        last = "0-0"
        while True:
            ran = self.queue.drain(max_jobs=1)
            for event in self.store.read_events(task_id, after=last, count=1000):
                last = event.id
                if on_event is not None:
                    on_event(event)
            if ran == 0:
                break
        return self.task(task_id)

    def task(self, task_id: str) -> Task:
        """``GET /v1/tasks/{id}``."""
        return Task.model_validate(self.http.get(f"/v1/tasks/{task_id}").json())

    def jobs(self, task_id: str) -> list[Job]:
        """``GET /v1/tasks/{id}/jobs``."""
        return [Job.model_validate(j) for j in self.http.get(f"/v1/tasks/{task_id}/jobs").json()["jobs"]]

    def close(self) -> None:
        """Stop every in-process app."""
        self.http.close()
        self._gateway_transport.close()
        self.clients.close()
        for t in self._transports.values():
            t.close()

    def __enter__(self) -> EmbeddedStack:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


def build_report(stack: EmbeddedStack, task: Task, benchmark: str, seed: int, wall_s: float) -> dict[str, Any]:
    """The demo's report: outcome, errors and, per attempt, the plan, the chosen sub-goals and any error."""
    attempts: dict[int, dict[str, Any]] = {}
    images: list[str] = []
    for job in stack.jobs(task.id):
        a = attempts.setdefault(job.attempt, {"attempt": job.attempt, "plan": None, "subgoals": [], "error": None})
        for value in job.summary.values():
            if isinstance(value, str) and value.endswith(".png"):
                images.append(value)
        if job.kind is JobKind.plan:
            output = stack.store.get_output(job.id) or {}
            a["plan"] = output.get("plan") or {"steps": job.summary.get("plan")}
        elif job.kind is JobKind.sample:
            for view in job.summary.get("candidates", []) or []:
                if isinstance(view, dict) and view.get("image"):
                    images.append(view["image"])
        elif job.kind is JobKind.select:
            a["subgoals"].append(
                {"step_index": job.step_index, "candidate": job.summary.get("index"), "pose": job.summary.get("pose")}
            )
        elif job.kind is JobKind.reflect:
            a["reflection"] = {"cause": job.summary.get("cause"), "advice": job.summary.get("advice")}
        if job.error is not None and a["error"] is None:
            a["error"] = {"job": job.kind.value, "step_index": job.step_index, **job.error.model_dump(mode="json")}
    result = task.result
    return {
        "task": benchmark,
        "task_id": task.id,
        "seed": seed,
        "status": task.status.value,
        "success": bool(result and result.success),
        "position_error_m": result.position_error_m if result else None,
        "orientation_error_deg": result.orientation_error_deg if result else None,
        "replans": result.replans if result else task.attempt,
        "message": result.message if result else (task.error.message if task.error else ""),
        "wall_s": round(wall_s, 2),
        "infrastructure_error": bool(task.error and task.error.code in INFRASTRUCTURE),
        "attempts": [attempts[k] for k in sorted(attempts)],
        "images": sorted({f"artifacts/{task.id}/{name}" for name in images}),
    }


def seed_range(text: str) -> list[int]:
    """The seeds of a command line's ``--seeds``: a range ``"0-23"`` (both ends included) or a list ``"1,4,7"``."""
    if "-" in text:
        lo, hi = text.split("-", 1)
        return list(range(int(lo), int(hi) + 1))
    return [int(s) for s in text.split(",")]


def episode_row(stack: EmbeddedStack, task: Task, started: float) -> dict[str, Any]:
    """One finished task as a measurement row: success, final errors (cm, deg), replans, the plans tried, wall
    seconds since ``started`` (``time.perf_counter()``) and the result's message."""
    r = task.result
    plans = [str(j.summary.get("plan", "?")) for j in stack.jobs(task.id) if j.kind.value == "plan"]
    return {
        "success": bool(r and r.success),
        "position_error_cm": round(100 * r.position_error_m, 2) if r and r.position_error_m else None,
        "orientation_error_deg": round(r.orientation_error_deg, 1)
        if r and r.orientation_error_deg is not None
        else None,
        "replans": r.replans if r else None,
        "plans": plans,
        "wall_s": round(time.perf_counter() - started, 1),
        "message": r.message if r else str(task.error),
    }


def _print_event(event: Event) -> None:
    data = event.data
    if event.type == "task.progress":
        print(f"  .. {data.get('message', '')}", flush=True)
    elif event.type in ("job.started",):
        step = "" if data.get("step_index") is None else f" step {data['step_index']}"
        print(f"[{data.get('kind', '?'):>7}] attempt {data.get('attempt')}{step} started", flush=True)
    elif event.type == "job.failed":
        err = data.get("error") or {}
        print(f"[{data.get('kind', '?'):>7}] failed: {err.get('code')}: {err.get('message')}", flush=True)
    elif event.type.startswith("task.") and event.type != "task.running":
        print(f"[   task] {event.type.split('.', 1)[1]}", flush=True)


def run_demo(
    *,
    task: str,
    seed: int,
    out: Path,
    instruction: str | None = None,
    max_replans: int = 3,
    planner_backend: str = "offline",
    quiet: bool = False,
    spec_file: Path | None = None,
    record: bool = False,
) -> int:
    """``adaptpnp demo``: exit 0 when the task succeeded, 1 when it failed, 2 on an error.

    With ``spec_file`` the scene is that file's custom scene (see :mod:`adaptpnp_cli.spec_file`) and ``seed``
    is the request's ``options.seed``, the seed of a custom scene's sampling and skills.
    """
    from adaptpnp.benchmarks import get
    from adaptpnp_cli.recordings import copy_recording, write_replay
    from adaptpnp_cli.spec_file import SpecFileError, default_instruction, load_spec_file

    if spec_file is not None:
        try:
            spec, file_instruction, file_options = load_spec_file(spec_file)
        except SpecFileError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        task = spec.name
        body = {
            "instruction": instruction or file_instruction or default_instruction(spec),
            "scene": {"spec": spec.model_dump(mode="json")},
            "options": {**file_options, "max_replans": max_replans, "seed": seed},
        }
    else:
        try:
            bench = get(task)
        except KeyError as exc:
            print(exc.args[0], file=sys.stderr)
            return 2
        body = {
            "instruction": instruction or bench.instruction,
            "scene": {"benchmark": task, "seed": seed},
            "options": {"max_replans": max_replans},
        }
    if record:  # the gateway writes the task's Rerun recording when it ends (task option record)
        body["options"]["record"] = True
    out.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    try:
        with EmbeddedStack(out / "artifacts", planner_backend=planner_backend) as stack:
            if not quiet:
                print(f"AdaptPNP demo: {task} seed {seed}, embedded stack (planner: {planner_backend})", flush=True)
            task_id = stack.submit(body)
            final = stack.run(task_id, on_event=None if quiet else _print_event)
            report = build_report(stack, final, task, seed, time.monotonic() - started)
            report["replay"] = write_replay(stack.store, task_id, out / "artifacts", out)
            if record:
                report["recording"] = copy_recording(out / "artifacts" / task_id / "task.rrd", out)
    except Exception as exc:  # an error, not a task failure: exit 2 with what went wrong
        print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    pe, oe = report["position_error_m"], report["orientation_error_deg"]
    errors = f"position error {pe * 100:.1f} cm, orientation error {oe:.1f} deg, " if pe is not None else ""
    print(
        f"{task} seed {seed}: {'SUCCEEDED' if report['success'] else 'FAILED'} ({errors}"
        f"{report['replans']} replans, {report['wall_s']:.1f} s); report: {out / 'report.json'}",
        flush=True,
    )
    if report.get("replay") and not quiet:
        print(f"replay: {out / report['replay']}", flush=True)
    if record and not quiet:
        print(
            f"Rerun recording: rerun {out / report['recording']}"
            if report.get("recording")
            else "no Rerun recording (is rerun-sdk installed? pip install -e '.[rerun]')",
            flush=True,
        )
    if report["status"] not in ("succeeded", "failed") or report["infrastructure_error"]:
        # the system could not run the task (a misconfigured planner endpoint, a service down): say what to fix
        print(f"error: the task could not run: {report['message']}", file=sys.stderr)
        return 2
    return 0 if report["success"] else 1
