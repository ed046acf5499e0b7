"""Tests generated from the benchmark registry: docstrings, oracles, seeded resets, scene export and custom scenes.

Every registered task gets the same checks (ManiSkill-style): its module documents description,
randomisation and success condition and registers an ``oracle_plan``; its reset is reproducible and
randomised within the paper's +-5 cm / +-30 degrees; its exported scene spec is accepted back by the
gateway as a custom scene and, run through the embedded stack with the oracle planner, ends the same
way as the benchmark form of the same seed.
"""

from __future__ import annotations

import importlib
import json
import math
import subprocess
import sys
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from adaptpnp.benchmarks import REGISTRY
from adaptpnp.contracts import SceneSpec
from adaptpnp.geometry import quat_to_matrix
from adaptpnp_cli import bench
from adaptpnp_cli.cli import main as cli_main

TASKS = sorted(REGISTRY)
ROOT = Path(__file__).resolve().parents[2]
#: Seeds of the spread check (none of them is a benchmark seed: the benchmark starts at 1000).
SPREAD_SEEDS = range(100, 120)
#: Seed of the custom-scene round trip.
ROUND_TRIP_SEED = 7
POSITION_SPREAD_M = 2 * 0.05
YAW_SPREAD_DEG = 2 * 30.0
EPS = 1e-6


def module_of(task: str):  # type: ignore[no-untyped-def]
    return importlib.import_module(f"adaptpnp.benchmarks.{task}")


def spec_of(task: str, seed: int) -> SceneSpec:
    return REGISTRY[task].make_scene(seed)


@pytest.mark.parametrize("task", TASKS)
def test_task_module_documents_itself_and_has_an_oracle(task: str) -> None:
    module = module_of(task)
    assert REGISTRY[task].make_scene.__module__ == module.__name__, (
        "docs/benchmarks.md reads the task's docstring from adaptpnp.benchmarks.<name>"
    )
    sections = bench.docstring_sections(module.__doc__ or "")
    for heading in bench.REQUIRED_SECTIONS:
        body = next((v for k, v in sections.items() if k.startswith(heading)), "")
        assert len(body) > 20, f"{module.__name__} docstring needs a {heading!r} section with real content"
    assert callable(REGISTRY[task].oracle_plan), f"{module.__name__} must register an oracle_plan(description)"
    assert REGISTRY[task].instruction and REGISTRY[task].description


@pytest.mark.parametrize("task", TASKS)
def test_oracle_backend_answers_with_the_tasks_plan_and_it_needs_a_non_prehensile_step(task: str) -> None:
    from adaptpnp.contracts import Primitive, check_plan
    from adaptpnp.sim.render import describe
    from adaptpnp.sim.world import World
    from services.planner.backends.oracle import OracleBackend
    from tests.planner.planner_factories import plan_request

    for seed in (0, 1, 2):
        spec = spec_of(task, seed)
        with World(spec) as world:
            description = describe(world)
        assert description.scene_name == spec.name
        expected = module_of(task).oracle_plan(description)
        answer = OracleBackend().plan(plan_request(description=description))
        assert answer.plan.steps == expected.steps
        check_plan(answer.plan, [o.name for o in spec.objects])
        primitives = {s.primitive for s in answer.plan.steps}
        assert primitives & {Primitive.push, Primitive.rotate}, f"{task}: the oracle plan has no non-prehensile step"


@pytest.mark.parametrize("task", TASKS)
def test_seeded_reset_is_reproducible_and_named_for_the_oracle(task: str) -> None:
    a, b = spec_of(task, 11), spec_of(task, 11)
    assert a.model_dump(mode="json") == b.model_dump(mode="json")
    assert a.name == f"{task}-11"  # the oracle planner reads the task from the scene name
    assert spec_of(task, 12).model_dump(mode="json") != a.model_dump(mode="json")


def _resting_state_and_heading(quat: tuple[float, float, float, float]) -> tuple[tuple[int, int], float]:
    """(which body axis points up and which way, the heading in degrees of the first horizontal body axis)."""
    r = quat_to_matrix(quat)
    up = int(np.argmax(np.abs(r[2, :])))
    sign = 1 if r[2, up] > 0 else -1
    k = next(i for i in range(3) if i != up)
    return (up, sign), math.degrees(math.atan2(r[1, k], r[0, k]))


def _circular_spread_deg(angles: list[float]) -> float:
    rad = [math.radians(a) for a in angles]
    mean = math.degrees(math.atan2(sum(map(math.sin, rad)), sum(map(math.cos, rad))))
    offsets = [(a - mean + 180.0) % 360.0 - 180.0 for a in angles]
    return max(offsets) - min(offsets)


@pytest.mark.parametrize("task", TASKS)
def test_initial_pose_spread_stays_within_the_papers_noise(task: str) -> None:
    """Over 20 seeds the object's x, y vary within +-5 cm and its yaw within +-30 degrees (per resting state)."""
    groups: dict[tuple[int, int], list[tuple[float, float, float]]] = defaultdict(list)
    targets = []
    for seed in SPREAD_SEEDS:
        spec = spec_of(task, seed)
        obj = next(o for o in spec.objects if o.name == spec.target.object)
        state, heading = _resting_state_and_heading(obj.pose.orientation)
        groups[state].append((obj.pose.position[0], obj.pose.position[1], heading))
        t = spec.target
        targets.append(tuple(t.pose.position) if t.pose is not None else tuple(t.region.center))  # type: ignore[union-attr]
    varied = False
    for state, rows in groups.items():
        xs, ys, yaws = zip(*rows, strict=True)
        for name, values in (("x", xs), ("y", ys)):
            spread = max(values) - min(values)
            assert spread <= POSITION_SPREAD_M + EPS, f"{task} {state}: initial {name} spreads {spread:.3f} m"
        yaw_spread = _circular_spread_deg(list(yaws))
        assert yaw_spread <= YAW_SPREAD_DEG + 1e-4, f"{task} {state}: initial yaw spreads {yaw_spread:.1f} deg"
        if len(rows) >= 5:
            varied |= (max(xs) - min(xs)) > 0.02 and (max(ys) - min(ys)) > 0.02 and yaw_spread > 10.0
    assert varied, f"{task}: the initial pose is not randomised (x, y by up to +-5 cm, yaw by up to +-30 degrees)"
    assert len(set(targets)) > 1, f"{task}: the target is not randomised"


@pytest.mark.parametrize("task", TASKS)
def test_scene_export_prints_the_tasks_spec(task: str, tmp_path: Path) -> None:
    out = tmp_path / f"{task}.json"
    assert cli_main(["scene", "export", task, "--seed", str(ROUND_TRIP_SEED), "--out", str(out)]) == 0
    exported = SceneSpec.model_validate_json(out.read_text())
    # equal to the last bit: validating a spec again must not change it (a custom scene then runs the same episode)
    assert exported.model_dump(mode="json") == spec_of(task, ROUND_TRIP_SEED).model_dump(mode="json")


def test_scene_export_command_prints_json_to_stdout() -> None:
    task = TASKS[0]
    proc = subprocess.run(
        [sys.executable, "-m", "adaptpnp_cli.cli", "scene", "export", task, "--seed", "3"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr
    exported = SceneSpec.model_validate(json.loads(proc.stdout)).model_dump(mode="json")
    assert exported == spec_of(task, 3).model_dump(mode="json")


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[object]:
    from adaptpnp_cli.embedded import EmbeddedStack

    with EmbeddedStack(tmp_path_factory.mktemp("registry-artifacts"), planner_backend="oracle") as s:
        yield s


@pytest.mark.parametrize("task", TASKS)
def test_gateway_accepts_the_exported_spec_as_a_custom_scene(task: str, stack, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "spec.json"
    assert cli_main(["scene", "export", task, "--seed", str(ROUND_TRIP_SEED), "--out", str(out)]) == 0
    body = {"instruction": REGISTRY[task].instruction, "scene": {"spec": json.loads(out.read_text())}}
    task_id = stack.submit(body)  # raises with the gateway's detail on a 4xx
    record = stack.task(task_id)
    assert record.scene_source == "custom" and record.status.value == "queued"


@pytest.mark.slow
def test_custom_scene_has_the_benchmarks_outcome(tmp_path: Path) -> None:
    """Each task's benchmark form and its exported spec as a custom scene run the same episode (oracle planner)."""
    specs = [
        bench.TrialSpec(task=t, seed=ROUND_TRIP_SEED, planner="oracle", scene_form=form)
        for t in TASKS
        for form in ("benchmark", "custom")
    ]
    records = bench.run_trials(specs, planner="oracle", workers=2, artifact_dir=tmp_path / "artifacts")
    by = {(r["task"], r["scene_form"]): r for r in records}
    for t in TASKS:
        a, b = by[(t, "benchmark")], by[(t, "custom")]
        # the same outcome, whatever it is (whether a task is solved is the benchmark's to report, not this test's)
        assert a["status"] == b["status"] and a["infrastructure_error"] == b["infrastructure_error"], (t, a, b)
        assert "planner_error" not in [e["code"] for e in a["errors"] + b["errors"]], (t, a["errors"], b["errors"])
        assert a["success"] == b["success"], (t, a, b)
        assert a["replans"] == b["replans"]
        assert [e["code"] for e in a["errors"]] == [e["code"] for e in b["errors"]]
        # the same episode to the last bit: the spec's JSON round trip is exact (quaternions already unit are
        # not renormalised, see geometry.quat_normalize) and physics is deterministic
        assert b["position_error_m"] == a["position_error_m"], (t, a, b)
        assert b["orientation_error_deg"] == a["orientation_error_deg"], (t, a, b)
