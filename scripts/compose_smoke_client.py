"""HTTP half of ``scripts/compose-smoke``: talks to the containerised gateway the way a user would.

Standard library only (it runs on the host, outside the containers, before or without the project's
dependencies). Sub-commands:

- ``readyz URL --timeout S``: waits until ``GET /readyz`` answers 200 with status ``ok``.
- ``auth URL``: checks that ``POST /v1/tasks`` without a key and with a wrong key is refused with 401.
- ``box URL --api-key K --seed N --timeout S``: submits the Box benchmark task through the gateway and polls
  it until it ends; exit 0 only when the task succeeded (status ``succeeded``, ``result.success`` true).

Every result is one JSON line on stdout, so the shell script can keep it in its summary.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import urllib.error
import urllib.request
import uuid
from typing import Any

TERMINAL = {"succeeded", "failed", "cancelled"}


def _request(
    method: str, url: str, *, body: dict[str, Any] | None = None, headers: dict[str, str] | None = None
) -> tuple[int, Any]:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, method=method, headers={"content-type": "application/json"})
    for k, v in (headers or {}).items():
        req.add_header(k, v)
    try:
        with urllib.request.urlopen(req, timeout=10) as resp:
            raw = resp.read()
            return resp.status, json.loads(raw) if raw else None
    except urllib.error.HTTPError as exc:
        raw = exc.read()
        try:
            return exc.code, json.loads(raw)
        except ValueError:
            return exc.code, raw.decode(errors="replace")


def readyz(base: str, timeout_s: float) -> int:
    deadline = time.monotonic() + timeout_s
    started = time.monotonic()
    last: Any = None
    while time.monotonic() < deadline:
        try:
            status, body = _request("GET", f"{base}/readyz")
            last = (status, body)
            if status == 200 and isinstance(body, dict) and body.get("status") == "ok":
                print(
                    json.dumps(
                        {"readyz": "ok", "waited_s": round(time.monotonic() - started, 1), "checks": body.get("checks")}
                    )
                )
                return 0
        except (urllib.error.URLError, OSError) as exc:
            last = repr(exc)
        time.sleep(1.0)
    print(json.dumps({"readyz": "timeout", "timeout_s": timeout_s, "last": last}))
    return 1


def auth(base: str) -> int:
    body = {"instruction": "Move the box to the target pose.", "scene": {"benchmark": "box", "seed": 0}}
    results = {}
    for label, headers in (("no_key", {}), ("wrong_key", {"Authorization": "Bearer not-a-key"})):
        status, _ = _request("POST", f"{base}/v1/tasks", body=body, headers=headers)
        results[label] = status
    ok = all(v == 401 for v in results.values())
    print(json.dumps({"auth": "ok" if ok else "not enforced", **results}))
    return 0 if ok else 1


def box(base: str, api_key: str | None, seed: int, timeout_s: float) -> int:
    headers = {"Idempotency-Key": f"compose-smoke-{uuid.uuid4().hex}"}
    if api_key:
        headers["Authorization"] = f"Bearer {api_key}"
    body = {"instruction": "Move the box to the target pose.", "scene": {"benchmark": "box", "seed": seed}}
    started = time.monotonic()
    status, answer = _request("POST", f"{base}/v1/tasks", body=body, headers=headers)
    if status not in (200, 201, 202) or not isinstance(answer, dict) or "task_id" not in answer:
        print(json.dumps({"box": "not accepted", "http_status": status, "body": answer}))
        return 1
    task_id = answer["task_id"]
    deadline = started + timeout_s
    task: Any = None
    while time.monotonic() < deadline:
        status, task = _request("GET", f"{base}/v1/tasks/{task_id}", headers=headers)
        if status == 200 and isinstance(task, dict) and task.get("status") in TERMINAL:
            break
        time.sleep(1.0)
    elapsed = round(time.monotonic() - started, 1)
    if not isinstance(task, dict) or task.get("status") not in TERMINAL:
        print(json.dumps({"box": "timeout", "task_id": task_id, "elapsed_s": elapsed, "last": task}))
        return 1
    result = task.get("result") or {}
    ok = task["status"] == "succeeded" and bool(result.get("success"))
    _, jobs = _request("GET", f"{base}/v1/tasks/{task_id}/jobs", headers=headers)
    listed = jobs.get("jobs") if isinstance(jobs, dict) else jobs
    kinds = [j.get("kind") for j in listed] if isinstance(listed, list) else None
    summary = {
        "box": "succeeded" if ok else "failed",
        "task_id": task_id,
        "status": task["status"],
        "seed": seed,
        "elapsed_s": elapsed,
        "replans": result.get("replans"),
        "jobs": kinds,
    }
    if not ok:
        summary["result"] = result
        summary["error"] = task.get("error")
    print(json.dumps(summary))
    return 0 if ok else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("readyz")
    p.add_argument("url")
    p.add_argument("--timeout", type=float, default=120.0)
    p = sub.add_parser("auth")
    p.add_argument("url")
    p = sub.add_parser("box")
    p.add_argument("url")
    p.add_argument("--api-key", default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--timeout", type=float, default=240.0)
    args = parser.parse_args(argv)
    base = args.url.rstrip("/")
    if args.cmd == "readyz":
        return readyz(base, args.timeout)
    if args.cmd == "auth":
        return auth(base)
    return box(base, args.api_key, args.seed, args.timeout)


if __name__ == "__main__":
    sys.exit(main())
