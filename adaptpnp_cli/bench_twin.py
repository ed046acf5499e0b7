"""Throughput of the twin: candidates settled per second, the two-worker speedup, one whole job with renders.

``adaptpnp bench-twin`` measures through the service path: the sampling job is cut into chunk tasks
that a :class:`~services.twin.worker.CeleryRunner` fans out over a Redis broker to real Celery worker
processes (``celery -A services.twin.worker worker --pool prefork``), which this command starts and
stops itself. Without ``--broker-url`` it starts a private ``redis-server`` on a free loopback port
(no persistence) and stops it afterwards; with one, every key and the queue get a fresh unique prefix,
so nothing else on that Redis is touched or consumed, and the run's keys are deleted at the end.

Figures (``--json FILE`` writes them, plus context such as the machine's load):

- ``single_object_per_s``: candidates settled and classified per second by ONE worker process, one-object
  scene (the Box task), measured as the job's wall time at the caller (publish, queue, simulate, store
  the result, gather) over its candidates.
- ``clutter_per_s``: the same in a six-object scene (:func:`clutter_scene`).
- ``speedup_2_workers``: the one-object rate with two worker processes over the rate with one.
- ``job_with_renders_s``: one whole sampling job (``POST /v1/sample`` of the twin's HTTP app in celery
  mode: validate, fan out, gather, rank, render the top four), with two worker processes.
- ``job_with_renders_next_grasp_s``: the same job for the Edge card with a grasp as the next step, so the
  ranking checks the arm's grasp on the top candidates (:func:`grasp_job_request`).
- ``celery_round_trip_ms``: a one-candidate chunk's wall time minus its time inside the worker.
- ``worker_cores_1`` / ``worker_cores_2``: CPU the worker processes got during the one-object job with one
  and with two processes (CPU seconds over wall seconds): the speedup is bounded by what the machine gave.
- ``single_object_per_worker_cpu_s`` / ``clutter_per_worker_cpu_s``: candidates per CPU second of the one
  worker process (its rate were a core all its own).
- ``inline``: the same rates and job time in this process (no Celery), for comparison, and the clutter
  rate of one world with sleeping bystanders and without (:func:`settle_rate`).

The rates are what the machine gave at that moment: the two cores are shared, so the load average
before and after is recorded beside them. ``python -m adaptpnp_cli.bench_twin`` runs the same command.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from adaptpnp.benchmarks import get
from adaptpnp.contracts import FixtureSpec, ObjectSpec, PlanStep, Pose, SampleRequest, SceneSpec
from adaptpnp.geometry import quat_from_yaw
from adaptpnp_cli.progress import Progress

if TYPE_CHECKING:  # the sampler (and pybullet) load only when something is measured, not for `adaptpnp --help`
    from services.twin.types import SampleEvaluation

#: The JSON keys the issue asks for (more keys follow them).
REQUIRED_KEYS = ("single_object_per_s", "clutter_per_s", "speedup_2_workers", "job_with_renders_s")


class BenchTwinError(RuntimeError):
    """The benchmark could not run (no redis-server, a worker that did not start, a job that failed)."""


# -- scenes and requests --------------------------------------------------------------------------


def clutter_scene(seed: int = 0, extra: int = 5) -> SceneSpec:
    """The Box scene plus ``extra`` 4 cm movable blocks (six objects by default) and a wall fixture."""
    spec = get("box").make_scene(seed)
    data = spec.model_dump(mode="json")
    for i in range(extra):
        angle = 2 * math.pi * i / max(extra, 1)
        block = ObjectSpec(
            name=f"block{i}",
            size=(0.04, 0.04, 0.04),
            mass=0.1,
            color=(0.2, min(1.0, 0.3 + 0.1 * i), 0.8, 1.0),
            pose=Pose(
                position=(0.30 + 0.09 * math.cos(angle), -0.30 + 0.09 * math.sin(angle), 0.02),
                orientation=quat_from_yaw(0.3 * i),
            ),
        )
        data["objects"].append(block.model_dump(mode="json"))
    wall = FixtureSpec(
        name="wall", size=(0.30, 0.03, 0.10), pose=Pose(position=(0.75, 0.30, 0.05)), color=(0.5, 0.5, 0.55, 1.0)
    )
    data["fixtures"] = [wall.model_dump(mode="json")]
    data["name"] = f"box-clutter-{seed}"
    return SceneSpec.model_validate(data)


def push_request(
    spec: SceneSpec, n: int, *, render: bool = False, seed: int = 0, chunk_size: int | None = None
) -> SampleRequest:
    """A push request for the box around its target (one chunk unless ``chunk_size`` is given)."""
    assert spec.target.pose is not None
    return SampleRequest(
        scene=spec,
        step=PlanStep(primitive="push", object="box", params={"place": "target"}),
        anchor=spec.target.pose.position,
        position_radius_m=0.03,
        yaw_range_rad=0.5,
        n_candidates=n,
        chunk_size=chunk_size or n,
        render=render,
        seed=seed,
    )


# -- in this process (no Celery) -------------------------------------------------------------------


def candidates_per_second(spec: SceneSpec, n: int = 2048, *, seed: int = 0) -> float:
    """Candidates settled and classified per second in this process (world already built, as in a worker)."""
    from services.twin.pipeline import InlineRunner, evaluate_all
    from services.twin.world_cache import WorldCache

    runner = InlineRunner(WorldCache(1))
    evaluate_all(push_request(spec, 4, seed=seed), runner)  # build the world outside the timing
    t0 = time.perf_counter()
    evaluate_all(push_request(spec, n, seed=seed), runner)
    return n / (time.perf_counter() - t0)


def job_with_renders_s(spec: SceneSpec, n: int = 64, *, seed: int = 0) -> float:
    """Wall time of one whole sampling job (``n`` candidates, ranking, four renders) in a warm process."""
    from services.twin.pipeline import InlineRunner, sample
    from services.twin.world_cache import WorldCache

    cache = WorldCache(1)
    runner = InlineRunner(cache)
    sample(push_request(spec, 4, render=True, seed=seed), runner, cache=cache)
    t0 = time.perf_counter()
    sample(push_request(spec, n, render=True, seed=seed), runner, cache=cache)
    return time.perf_counter() - t0


def settle_rate(spec: SceneSpec, n: int, *, sleeping: bool, seed: int = 0) -> float:
    """Candidates settled per second by one :class:`~services.twin.settle.TwinWorld`, bystanders sleeping or not.

    The world's own loop only (no chunk wrapper): the fair comparison of sleeping on and off.
    """
    from services.twin.generators import generate
    from services.twin.scene import current_poses
    from services.twin.settle import TwinWorld
    from services.twin.validation import validate_request

    request = push_request(spec, n, seed=seed)
    name = validate_request(request).name
    placements = generate(request, range(n))
    current = current_poses(request)
    world = TwinWorld(spec, sleeping=sleeping)
    try:
        world.evaluate(name, placements[0], current)
        t0 = time.perf_counter()
        for placement in placements:
            world.evaluate(name, placement, current)
        return n / (time.perf_counter() - t0)
    finally:
        world.close()


def run(n: int = 2048) -> dict[str, Any]:
    """The in-process figures for the Box scene (one object) and its six-object clutter variant."""
    box = get("box").make_scene(0)
    return {
        "single_object_per_s": round(candidates_per_second(box, n), 1),
        "clutter_per_s": round(candidates_per_second(clutter_scene(0), max(256, n // 4)), 1),
        "job_with_renders_s": round(job_with_renders_s(box), 4),
        "n_candidates": n,
    }


# -- through the service: a broker and real worker processes ---------------------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def private_redis(timeout_s: float = 10.0) -> Iterator[str]:
    """``redis-server`` on a free loopback port without persistence; yields its URL, stops it afterwards."""
    import redis

    binary = shutil.which("redis-server")
    if binary is None:
        raise BenchTwinError("redis-server is not installed: install it (Debian: redis-server) or pass --broker-url")
    port = _free_port()
    proc = subprocess.Popen(
        [binary, "--port", str(port), "--bind", "127.0.0.1", "--save", "", "--appendonly", "no", "--daemonize", "no"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    url = f"redis://127.0.0.1:{port}/0"
    try:
        client = redis.Redis.from_url(url, socket_timeout=1.0)
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                client.ping()
                break
            except redis.ConnectionError:
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise BenchTwinError(f"the private redis-server on port {port} did not start") from None
                time.sleep(0.05)
        client.close()
        yield url
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


@dataclass
class WorkerPool:
    """One Celery worker (``--pool prefork -c processes``) on the bench's own queue, and its log."""

    processes: int
    popen: subprocess.Popen[bytes]
    log: Path


def _stop_process_group(popen: subprocess.Popen[bytes], grace_s: float = 10.0) -> None:
    """SIGTERM the worker's process group (it was started in a session of its own), SIGKILL after ``grace_s``."""
    if popen.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(popen.pid, signal.SIGTERM)
        with contextlib.suppress(subprocess.TimeoutExpired):
            popen.wait(timeout=grace_s)
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(popen.pid, signal.SIGKILL)  # children that outlived their parent
    with contextlib.suppress(subprocess.TimeoutExpired):
        popen.wait(timeout=5)


@contextlib.contextmanager
def worker_pool(settings: Any, processes: int, log_dir: Path, *, start_timeout_s: float = 60.0) -> Iterator[WorkerPool]:
    """Start ``processes`` twin worker processes consuming ``settings.queue``; stop them afterwards."""
    from services.twin.worker import create_celery_app, ping_workers

    name = f"{settings.key_prefix}-{processes}"
    cmd = [
        sys.executable, "-m", "celery", "-A", "services.twin.worker", "worker", "-Q", settings.queue,
        "--pool", "prefork", "-c", str(processes), "-n", f"{name}@%h",
        "--without-gossip", "--without-mingle", "--without-heartbeat", "--loglevel", "WARNING",
    ]  # fmt: skip
    env = {
        **os.environ,
        "TWIN_REDIS_URL": settings.redis_url,
        "TWIN_KEY_PREFIX": settings.key_prefix,
        "TWIN_QUEUE": settings.queue,
        "TWIN_MODE": "celery",
    }
    env.pop("REDIS_URL", None)
    log = log_dir / f"worker-{processes}.log"
    with log.open("wb") as out:
        popen = subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    pool = WorkerPool(processes, popen, log)
    try:
        app = create_celery_app(settings)
        deadline = time.monotonic() + start_timeout_s
        while not any(w.startswith(name + "@") for w in ping_workers(app, 1.0, settings.queue)):
            if popen.poll() is not None or time.monotonic() > deadline:
                tail = log.read_text(errors="replace")[-2000:]
                raise BenchTwinError(f"the twin worker ({processes} processes) did not come up; its log ends:\n{tail}")
        yield pool
    finally:
        _stop_process_group(popen)


def worker_cpu_s(pool: WorkerPool) -> float:
    """CPU seconds (user + system) used so far by the worker's processes (main process and pool children)."""
    import psutil

    try:
        parent = psutil.Process(pool.popen.pid)
        procs = [parent, *parent.children(recursive=True)]
    except psutil.Error:
        return float("nan")
    total = 0.0
    for proc in procs:
        with contextlib.suppress(psutil.Error):
            times = proc.cpu_times()
            total += times.user + times.system
    return total


def _timed(runner: Any, request: SampleRequest) -> tuple[float, SampleEvaluation]:
    from services.twin.pipeline import evaluate_all

    t0 = time.perf_counter()
    evaluation = evaluate_all(request, runner)
    return time.perf_counter() - t0, evaluation


def _worker_rate(evaluation: SampleEvaluation) -> float:
    """Candidates per second inside the workers (chunk compute time only, no queueing)."""
    busy = sum(c.elapsed_s for c in evaluation.chunks)
    return len(evaluation.outcomes) / busy if busy > 0 else float("nan")


@dataclass(frozen=True)
class BenchTwinConfig:
    """Sizes and limits of one ``adaptpnp bench-twin`` run."""

    n_single: int = 2048  #: candidates of the one-object job
    n_clutter: int = 512  #: candidates of the six-object job
    chunk_size: int = 256  #: candidates per chunk task of the throughput jobs (8 chunks of the one-object job)
    job_candidates: int = 64  #: candidates of the job with renders (the request's default)
    job_chunk_size: int = 32  #: its chunk size (the request's default)
    job_repeats: int = 3  #: the job with renders is timed this often (median reported)
    round_trips: int = 10  #: one-candidate jobs timed for the Celery round trip (median reported)
    inline: bool = True  #: also measure in this process
    grasp_job: bool = True  #: also time a job whose next step is a grasp (:func:`grasp_job_request`)
    broker_url: str | None = None  #: an existing Redis; None: start a private redis-server
    timeout_s: float = 300.0  #: limit of any one job's gather


def grasp_job_request(n: int, chunk_size: int) -> SampleRequest:
    """The Edge task's card pushed toward its target with a grasp next: ranking then checks each top
    candidate's grasp for the arm (the usual shape of a push step before a pick)."""
    spec = get("edge").make_scene(0)
    card = spec.objects[0].name
    assert spec.target.pose is not None
    return SampleRequest(
        scene=spec,
        step=PlanStep(primitive="push", object=card, params={"place": "target"}),
        next_step=PlanStep(primitive="grasp", object=card),
        anchor=spec.target.pose.position,
        position_radius_m=0.03,
        yaw_range_rad=0.5,
        n_candidates=n,
        chunk_size=chunk_size,
        render=True,
    )


def _time_job(client: Any, request: SampleRequest, repeats: int) -> tuple[list[float], int]:
    """Wall times of ``repeats`` ``POST /v1/sample`` of ``request`` after one warm-up, and the images returned."""
    body = request.model_dump(mode="json")
    times: list[float] = []
    n_images = 0
    for i in range(repeats + 1):  # the first builds the API process's render world
        t0 = time.perf_counter()
        r = client.post("/v1/sample", json=body)
        dt = time.perf_counter() - t0
        if r.status_code != 200:
            raise BenchTwinError(f"POST /v1/sample answered {r.status_code}: {r.text[:500]}")
        n_images = sum(c.get("image") is not None for c in r.json()["candidates"])
        if i:
            times.append(dt)
    return times, n_images


def _delete_keys(url: str, pattern: str) -> int:
    """Delete the keys matching ``pattern`` (this run's own prefix) from the Redis at ``url``."""
    import redis

    client = redis.Redis.from_url(url, socket_timeout=2.0)
    try:
        keys = list(client.scan_iter(match=pattern, count=500))
        return int(client.delete(*keys)) if keys else 0
    finally:
        client.close()


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def run_service(config: BenchTwinConfig, echo: Callable[[str], None] = print) -> dict[str, Any]:
    """Every figure, measured through Celery workers over a broker (see the module docstring)."""
    from fastapi.testclient import TestClient

    from services.twin.app import create_app
    from services.twin.pipeline import evaluate_all
    from services.twin.settings import TwinSettings
    from services.twin.worker import CeleryRunner

    t_start = time.perf_counter()
    load_start = _load()
    box, clutter = get("box").make_scene(0), clutter_scene(0)
    single = push_request(box, config.n_single, chunk_size=config.chunk_size)
    crowd = push_request(clutter, config.n_clutter, chunk_size=config.chunk_size)
    figures: dict[str, Any] = {}
    details: dict[str, Any] = {}
    tag = f"benchtwin-{uuid.uuid4().hex[:8]}"

    with contextlib.ExitStack() as stack:
        url = config.broker_url or stack.enter_context(private_redis())
        settings = TwinSettings(
            mode="celery",
            redis_url=url,
            key_prefix=tag,
            queue=tag,
            gather_timeout_s=config.timeout_s,
            readiness_timeout_s=1.0,
        )
        log_dir = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="bench-twin-")))
        runner = CeleryRunner.from_settings(settings)
        echo(f"[bench-twin] broker {'given' if config.broker_url else 'private redis-server'}, queue {tag}")

        def warm(processes: int) -> None:
            # every process builds both worlds before any timing (and imports what a first task imports)
            for spec in (box, clutter):
                evaluate_all(push_request(spec, 8 * 2 * processes, chunk_size=8), runner)

        rates: dict[int, dict[str, float]] = {}
        for processes in (1, 2):
            with worker_pool(settings, processes, log_dir) as pool:
                echo(f"[bench-twin] {processes} worker process(es) up; warming up")
                warm(processes)
                rates[processes] = {}
                for label, request in (("single", single), ("clutter", crowd)):
                    cpu0 = worker_cpu_s(pool)
                    wall, evaluation = _timed(runner, request)
                    cores = (worker_cpu_s(pool) - cpu0) / wall
                    per_s = request.n_candidates / wall
                    rates[processes][label] = per_s
                    rates[processes][f"{label}_in_worker"] = _worker_rate(evaluation) * processes
                    rates[processes][f"{label}_cores"] = cores
                    rates[processes][f"{label}_per_cpu_s"] = per_s / cores if cores > 0 else float("nan")
                    pids = len({c.pid for c in evaluation.chunks})
                    echo(
                        f"[bench-twin] {processes} process(es), {label}: {request.n_candidates} candidates in "
                        f"{wall:.2f} s = {per_s:.0f}/s ({pids} pid(s), {len(evaluation.chunks)} chunks; the workers "
                        f"got {cores:.2f} cores)"
                    )
                if processes == 1:
                    trips = []
                    for i in range(config.round_trips):
                        wall, evaluation = _timed(runner, push_request(box, 1, seed=i))
                        trips.append(1000 * (wall - evaluation.chunks[0].elapsed_s))
                    details["celery_round_trip_ms"] = round(statistics.median(trips), 2)
                    echo(f"[bench-twin] Celery round trip (one-candidate job): {details['celery_round_trip_ms']} ms")
                else:
                    client = TestClient(create_app(settings))
                    job = push_request(box, config.job_candidates, render=True, chunk_size=config.job_chunk_size)
                    times, n_images = _time_job(client, job, config.job_repeats)
                    details["job_n_images"] = n_images
                    echo(
                        f"[bench-twin] job with renders ({config.job_candidates} candidates, {n_images} renders, "
                        f"2 processes): median {statistics.median(times):.3f} s of {len(times)}"
                    )
                    figures["job_with_renders_s"] = round(statistics.median(times), 4)
                    if config.grasp_job:
                        job = grasp_job_request(config.job_candidates, config.job_chunk_size)
                        times, _ = _time_job(client, job, config.job_repeats)
                        details["job_with_renders_next_grasp_s"] = round(statistics.median(times), 4)
                        echo(
                            f"[bench-twin] the same for the Edge card with a grasp next (the ranking checks the "
                            f"grasp): median {statistics.median(times):.3f} s of {len(times)}"
                        )

        figures["single_object_per_s"] = round(rates[1]["single"], 1)
        figures["clutter_per_s"] = round(rates[1]["clutter"], 1)
        figures["speedup_2_workers"] = round(rates[2]["single"] / rates[1]["single"], 3)
        figures = {k: figures[k] for k in REQUIRED_KEYS}
        figures["speedup_2_workers_clutter"] = round(rates[2]["clutter"] / rates[1]["clutter"], 3)
        figures["two_workers_single_object_per_s"] = round(rates[2]["single"], 1)
        figures["two_workers_clutter_per_s"] = round(rates[2]["clutter"], 1)
        figures["in_worker_single_object_per_s"] = round(rates[1]["single_in_worker"], 1)
        figures["in_worker_clutter_per_s"] = round(rates[1]["clutter_in_worker"], 1)
        # CPU the worker processes got during the timed jobs, in cores (CPU seconds over wall seconds): with
        # two processes well under 2, the other load on the machine took the second core, not the twin
        figures["worker_cores_1"] = round(rates[1]["single_cores"], 2)
        figures["worker_cores_2"] = round(rates[2]["single_cores"], 2)
        # candidates per CPU second of the worker processes: the per-process rate were a core all theirs
        figures["single_object_per_worker_cpu_s"] = round(rates[1]["single_per_cpu_s"], 1)
        figures["clutter_per_worker_cpu_s"] = round(rates[1]["clutter_per_cpu_s"], 1)
        figures.update(details)
        if config.broker_url:  # a shared Redis: leave nothing of ours behind (results, bindings, records)
            _delete_keys(url, f"{tag}:*")

    if config.inline:
        echo("[bench-twin] in this process (no Celery)")
        figures["inline"] = {
            "single_object_per_s": round(candidates_per_second(box, config.n_single), 1),
            "clutter_per_s": round(candidates_per_second(clutter, config.n_clutter), 1),
            "job_with_renders_s": round(job_with_renders_s(box, config.job_candidates), 4),
            "clutter_world_sleeping_per_s": round(settle_rate(clutter, config.n_clutter, sleeping=True), 1),
            "clutter_world_no_sleeping_per_s": round(settle_rate(clutter, config.n_clutter, sleeping=False), 1),
        }
        echo(
            f"[bench-twin] clutter in one world: {figures['inline']['clutter_world_sleeping_per_s']:.0f}/s with "
            f"sleeping bystanders, {figures['inline']['clutter_world_no_sleeping_per_s']:.0f}/s without"
        )
    figures["config"] = {
        "n_single": config.n_single,
        "n_clutter": config.n_clutter,
        "chunk_size": config.chunk_size,
        "job_candidates": config.job_candidates,
        "job_chunk_size": config.job_chunk_size,
    }
    figures["machine"] = {
        "cpu_count": os.cpu_count(),
        "load_avg_start": load_start,
        "load_avg_end": _load(),
        "python": sys.version.split()[0],
    }
    figures["wall_s"] = round(time.perf_counter() - t_start, 1)
    return figures


# -- command line ----------------------------------------------------------------------------------


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``adaptpnp bench-twin`` options."""
    d = BenchTwinConfig()
    p.add_argument("--n-single", type=int, default=d.n_single, help="candidates of the one-object job")
    p.add_argument("--n-clutter", type=int, default=d.n_clutter, help="candidates of the six-object job")
    p.add_argument("--chunk-size", type=int, default=d.chunk_size, help="candidates per chunk task")
    p.add_argument("--job-candidates", type=int, default=d.job_candidates, help="candidates of the job with renders")
    p.add_argument("--job-repeats", type=int, default=d.job_repeats, help="timed runs of the job with renders")
    p.add_argument("--round-trips", type=int, default=d.round_trips, help="one-candidate jobs for the round trip")
    p.add_argument("--broker-url", default=None, help="Redis to use (default: start a private redis-server)")
    p.add_argument("--timeout-s", type=float, default=d.timeout_s, help="limit of any one job, seconds")
    p.add_argument("--no-inline", action="store_true", help="skip the in-process comparison figures")
    p.add_argument("--no-grasp-job", action="store_true", help="skip the job whose next step is a grasp")
    p.add_argument("--json", default=None, help="also write the figures to this file as JSON")


def run_command(args: argparse.Namespace) -> int:
    """``adaptpnp bench-twin``: 0 when every figure was measured, 2 when the benchmark could not run."""
    sizes = (args.n_single, args.n_clutter, args.chunk_size, args.job_candidates, args.job_repeats, args.round_trips)
    if min(sizes) < 1 or max(args.n_single, args.n_clutter, args.job_candidates) > 4096:
        print("error: sizes must be at least 1 and candidate counts at most 4096", file=sys.stderr)
        return 2
    config = BenchTwinConfig(
        n_single=args.n_single,
        n_clutter=args.n_clutter,
        chunk_size=args.chunk_size,
        job_candidates=args.job_candidates,
        job_chunk_size=min(BenchTwinConfig.job_chunk_size, args.job_candidates),
        job_repeats=args.job_repeats,
        round_trips=args.round_trips,
        inline=not args.no_inline,
        grasp_job=not args.no_grasp_job,
        broker_url=args.broker_url,
        timeout_s=args.timeout_s,
    )
    # one line per measured phase: 1 start, 4 with one worker, 4 (5 with the grasp job) with two, 2 inline
    phases = 9 + int(config.grasp_job) + 2 * int(config.inline)
    bar = Progress(phases, "bench-twin", echo=lambda line: print(line, flush=True)).start()
    try:
        figures = run_service(config, echo=bar.advance)
    except Exception as exc:  # a missing redis-server, a dead worker, a failed job: say what and stop
        bar.close()
        print(f"error: bench-twin could not run: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    bar.close()
    targets = {"single_object_per_s": 800, "clutter_per_s": 400, "speedup_2_workers": 1.6}
    for key in REQUIRED_KEYS:
        note = f"(target >= {targets[key]})" if key in targets else "(target < 1.5 s)"
        print(f"{key}: {figures[key]} {note}")
    if "job_with_renders_next_grasp_s" in figures:
        print(f"job_with_renders_next_grasp_s: {figures['job_with_renders_next_grasp_s']} (a grasp next: ranked by it)")
    print(f"load average before/after: {figures['machine']['load_avg_start']} / {figures['machine']['load_avg_end']}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m adaptpnp_cli.bench_twin``: the same as ``adaptpnp bench-twin``."""
    parser = argparse.ArgumentParser(prog="adaptpnp bench-twin", description=__doc__.split("\n\n")[0])
    add_arguments(parser)
    return run_command(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
