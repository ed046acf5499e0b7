"""One MPPI benchmark trial on an embedded stack: the same trial record ``results.json`` holds for the full loop."""

from __future__ import annotations

import os
import time
import uuid
from typing import Any

from adaptpnp_cli.baselines.mppi import MPPISettings, run_episode


def run_mppi_trial(stack: Any, spec: Any, settings: MPPISettings | None = None) -> dict[str, Any]:
    """Run one MPPI episode of ``spec.task`` at ``spec.seed`` through the stack's twin and executor clients.

    The record has every key of :func:`adaptpnp_cli.bench.runner.run_trial_on`'s (``replans`` is 0: MPPI replans
    every poke by construction, it never re-plans a task), plus ``method``, ``pokes``, ``rollouts``,
    ``rollout_wall_s``, ``stopped`` and ``cost_trace`` (the cost after each executed poke).
    """
    from adaptpnp.benchmarks import get
    from adaptpnp.errors import INFRASTRUCTURE
    from services.common.clients import ServiceCallError

    started = time.monotonic()
    scene = get(spec.task).make_scene(spec.seed)
    episode_id = f"mppi-{spec.task}-{spec.seed}-{uuid.uuid4().hex[:8]}"
    try:
        out = run_episode(
            stack.clients.twin, stack.clients.executor, scene, episode_id=episode_id, seed=spec.seed, settings=settings
        )
        infra, status = False, "succeeded" if out["success"] else "failed"
    except ServiceCallError as exc:
        code = exc.error.code.value
        out = {"success": False, "position_error_m": None, "orientation_error_deg": None, "in_region": None,
               "message": exc.error.message, "pokes": 0, "rollouts": 0, "rollout_wall_s": 0.0, "stopped": "error",
               "cost_trace": [], "errors": [{"attempt": 0, "job": "mppi", "step_index": None, "code": code,
                                             "message": exc.error.message}]}  # fmt: skip
        infra, status = exc.error.code in INFRASTRUCTURE, "failed"
    return {
        "task": spec.task,
        "seed": spec.seed,
        "scene_form": spec.scene_form,
        "ablation": None,
        "method": "mppi",
        "max_replans": 0,
        "success": bool(out["success"]),
        "position_error_m": out["position_error_m"],
        "orientation_error_deg": out["orientation_error_deg"],
        "in_region": out["in_region"],
        "replans": 0,
        "errors": out["errors"],
        "status": status,
        "message": out["message"],
        "infrastructure_error": infra,
        "task_id": episode_id,
        "artifact_dir": None,
        "artifacts": [],
        "worker_pid": os.getpid(),
        "wall_s": round(time.monotonic() - started, 3),
        "pokes": out["pokes"],
        "rollouts": out["rollouts"],
        "rollout_wall_s": out["rollout_wall_s"],
        "stopped": out["stopped"],
        "cost_trace": out["cost_trace"],
    }
