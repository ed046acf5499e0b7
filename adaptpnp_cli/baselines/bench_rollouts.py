"""Throughput of the MPPI baseline's model: poke rollouts per second per twin worker, and the 1 -> 2 worker speedup.

``python -m adaptpnp_cli.baselines.bench_rollouts [--json FILE]`` builds one MPPI control step's request (the
Box scene at seed 2000, ``--samples`` sequences of ``--horizon`` pokes drawn by :class:`MPPIController` as in an
episode, chunks of ``--chunk-size``) and times it through the service path: a
:class:`~services.twin.worker.CeleryRunner` fans the chunks out as ``twin.rollout_chunk`` tasks over a private
``redis-server`` to real Celery worker processes (``celery -A services.twin.worker worker --pool prefork``),
first one process, then two (the worker pools and Redis of :mod:`adaptpnp_cli.bench_twin`). Each figure is the
median of ``--repeats`` requests after a warm-up that builds every process's world.

Figures: ``inline_per_s`` (this process, no Celery), ``per_s_1`` / ``per_s_2`` (rollouts per second at the
caller with one / two worker processes), ``per_worker_cpu_s_1`` (rollouts per CPU second of the one worker),
``speedup_2_workers`` and the CPU the workers got (``cores_1``, ``cores_2``): on the shared 2-core machine the
speedup is bounded by what the others' processes leave. A rollout is one whole sequence (``horizon`` pokes and
their settling).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any


def mppi_request(samples: int, horizon: int, chunk_size: int, seed: int = 2000) -> Any:
    """One control step's rollout request on the Box scene, sampled as an MPPI episode samples it."""
    from adaptpnp.benchmarks import get
    from adaptpnp.contracts.rollouts import RolloutRequest
    from adaptpnp_cli.baselines.mppi import MPPIController, MPPISettings, rollout_sequences

    scene = get("box").make_scene(seed)
    poses = {o.name: o.pose for o in scene.objects}
    ctl = MPPIController(scene, MPPISettings(samples=samples, horizon=horizon), seed=seed)
    seqs = rollout_sequences(scene, ctl.sample())
    return RolloutRequest(scene=scene, object_poses=poses, sequences=seqs, chunk_size=chunk_size)


def run(samples: int = 64, horizon: int = 2, chunk_size: int = 8, repeats: int = 3, echo: Any = print) -> dict:
    """Every figure (see the module docstring)."""
    from adaptpnp_cli.bench_twin import private_redis, worker_cpu_s, worker_pool
    from services.twin.rollouts import InlineRolloutRunner, RolloutWorldCache, rollout_all
    from services.twin.settings import TwinSettings
    from services.twin.worker import CeleryRunner

    request = mppi_request(samples, horizon, chunk_size)
    n = len(request.sequences)
    load = [round(x, 2) for x in os.getloadavg()]
    inline = InlineRolloutRunner(RolloutWorldCache(1))
    rollout_all(request, inline)
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        rollout_all(request, inline)
        walls.append(time.perf_counter() - t0)
    figures: dict[str, Any] = {"inline_per_s": round(n / statistics.median(walls), 1)}
    echo(f"[bench-rollouts] inline: {figures['inline_per_s']} rollouts/s ({n} sequences of {horizon} pokes)")
    tag = f"benchrollouts-{uuid.uuid4().hex[:8]}"
    with contextlib.ExitStack() as stack:
        url = stack.enter_context(private_redis())
        settings = TwinSettings(mode="celery", redis_url=url, key_prefix=tag, queue=tag, gather_timeout_s=300)
        log_dir = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="bench-rollouts-")))
        runner = CeleryRunner.from_settings(settings)
        for processes in (1, 2):
            with worker_pool(settings, processes, log_dir) as pool:
                for _ in range(2):  # every process builds its rollout world before the timing
                    rollout_all(request, runner)
                walls, cpus, pids = [], [], set()
                for _ in range(repeats):
                    cpu0 = worker_cpu_s(pool)
                    t0 = time.perf_counter()
                    result = rollout_all(request, runner)
                    walls.append(time.perf_counter() - t0)
                    cpus.append(worker_cpu_s(pool) - cpu0)
                    pids |= set(result.workers)
                wall = statistics.median(walls)
                figures[f"per_s_{processes}"] = round(n / wall, 1)
                figures[f"cores_{processes}"] = round(
                    statistics.median(c / w for c, w in zip(cpus, walls, strict=True)), 2
                )
                if processes == 1:
                    figures["per_worker_cpu_s_1"] = round(n / statistics.median(cpus), 1)
                echo(
                    f"[bench-rollouts] {processes} worker process(es): {figures[f'per_s_{processes}']} rollouts/s "
                    f"(median of {repeats}; {len(pids)} pid(s); the workers got {figures[f'cores_{processes}']} cores)"
                )
    figures["speedup_2_workers"] = round(figures["per_s_2"] / figures["per_s_1"], 3)
    figures.update(
        samples=n,
        horizon=horizon,
        chunk_size=chunk_size,
        repeats=repeats,
        load_before=load,
        load_after=[round(x, 2) for x in os.getloadavg()],
        cpu_count=os.cpu_count(),
    )
    return figures


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m adaptpnp_cli.baselines.bench_rollouts", description=__doc__)
    p.add_argument("--samples", type=int, default=64, help="sequences per request")
    p.add_argument("--horizon", type=int, default=2, help="pokes per sequence")
    p.add_argument("--chunk-size", type=int, default=8, help="sequences per Celery task")
    p.add_argument("--repeats", type=int, default=3, help="timed requests per worker count (the median is kept)")
    p.add_argument("--json", default=None, help="write the figures to this file")
    args = p.parse_args(argv)
    figures = run(args.samples, args.horizon, args.chunk_size, args.repeats)
    print(json.dumps(figures, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
