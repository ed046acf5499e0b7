"""Throughput of the twin in this process: candidates settled per second, and one whole job with renders.

``python -m services.twin.bench [--n 2048] [--json FILE]`` prints the figures; issue 4 wires them
into ``adaptpnp bench-twin`` (with the two-worker speedup). Not a timed test: numbers depend on the machine.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

from adaptpnp.benchmarks import get
from adaptpnp.contracts import FixtureSpec, ObjectSpec, PlanStep, Pose, SampleRequest, SceneSpec
from adaptpnp.geometry import quat_from_yaw
from services.twin.sampler import InlineRunner, WorldCache, evaluate_all, sample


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


def push_request(spec: SceneSpec, n: int, *, render: bool = False, seed: int = 0) -> SampleRequest:
    """A push request for the box around its target."""
    assert spec.target.pose is not None
    return SampleRequest(
        scene=spec,
        step=PlanStep(primitive="push", object="box", params={"place": "target"}),
        anchor=spec.target.pose.position,
        position_radius_m=0.03,
        yaw_range_rad=0.5,
        n_candidates=n,
        chunk_size=n,
        render=render,
        seed=seed,
    )


def candidates_per_second(spec: SceneSpec, n: int = 2048, *, seed: int = 0) -> float:
    """Candidates settled and classified per second in this process (world already built, as in a worker)."""
    runner = InlineRunner(WorldCache(1))
    evaluate_all(push_request(spec, 4, seed=seed), runner)  # build the world outside the timing
    t0 = time.perf_counter()
    evaluate_all(push_request(spec, n, seed=seed), runner)
    return n / (time.perf_counter() - t0)


def job_with_renders_s(spec: SceneSpec, n: int = 64, *, seed: int = 0) -> float:
    """Wall time of one whole sampling job (``n`` candidates, ranking, four renders) in a warm process."""
    cache = WorldCache(1)
    runner = InlineRunner(cache)
    sample(push_request(spec, 4, render=True, seed=seed), runner, cache=cache)
    t0 = time.perf_counter()
    sample(push_request(spec, n, render=True, seed=seed), runner, cache=cache)
    return time.perf_counter() - t0


def run(n: int = 2048) -> dict[str, Any]:
    """The figures for the Box scene (one object) and its six-object clutter variant."""
    box = get("box").make_scene(0)
    return {
        "single_object_per_s": round(candidates_per_second(box, n), 1),
        "clutter_per_s": round(candidates_per_second(clutter_scene(0), max(256, n // 4)), 1),
        "job_with_renders_s": round(job_with_renders_s(box), 4),
        "n_candidates": n,
    }


def main(argv: list[str] | None = None) -> int:
    """Print the throughput figures (and write them as JSON with ``--json``)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, default=2048, help="candidates per measurement")
    parser.add_argument("--json", help="write the figures to this file as JSON")
    args = parser.parse_args(argv)
    figures = run(args.n)
    for key, value in figures.items():
        print(f"{key}: {value}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(figures, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
