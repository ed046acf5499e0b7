"""Task families: every variant is a valid custom scene, reproducible from its seed and inside its ranges."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptpnp.benchmarks import get
from adaptpnp.benchmarks.families import RANGES, family_names, make_variant
from adaptpnp_cli.bench.runner import BenchConfig, TrialSpec, task_body


def test_every_task_has_a_family() -> None:
    assert family_names() == ["box", "book", "edge", "wall", "slope", "slot", "tool_hook", "tool_pusher"]


@pytest.mark.parametrize("task", ["box", "book", "edge", "wall", "slope", "slot", "tool_hook", "tool_pusher"])
def test_variants_are_valid_reproducible_and_within_ranges(task: str) -> None:
    ranges = RANGES[task]
    mirrored = 0
    for seed in range(7000, 7020):
        v = make_variant(task, seed)
        assert v == make_variant(task, seed)
        base = get(task).make_scene(seed)
        ratio = np.asarray(v.object(v.target.object).size) / np.asarray(base.object(base.target.object).size)
        lo, hi = np.asarray(ranges.size_scale[0::2]), np.asarray(ranges.size_scale[1::2])
        assert np.all(ratio >= lo - 1e-9) and np.all(ratio <= hi + 1e-9), ratio
        m = v.object(v.target.object).mass / base.object(base.target.object).mass
        assert ranges.mass_scale[0] - 1e-9 <= m <= ranges.mass_scale[1] + 1e-9
        mirrored += int(np.sign(v.objects[0].pose.position[1]) != np.sign(base.objects[0].pose.position[1]))
        # the cameras are the task's, fitted to its table, mirrored or not (the image stays upright)
        assert (v.camera, v.top_camera) == (base.camera, base.top_camera)
    assert 0 < mirrored < 20  # some variants are mirrored, not all


def test_variants_differ_from_the_benchmark_scene() -> None:
    v, base = make_variant("edge", 7001), get("edge").make_scene(7001)
    assert v.object("card").size != base.object("card").size
    assert v.name == "edge_variant-7001"


def test_a_family_trial_sends_the_variant_as_a_custom_scene() -> None:
    config = BenchConfig(
        planner="offline", tasks=("wall",), trials=2, seed_base=7000, workers=1, out=None, scene_form="family"
    )  # type: ignore[arg-type]
    specs = config.trial_specs()
    assert [s.seed for s in specs] == [7000, 7001] and all(s.scene_form == "family" for s in specs)
    body = task_body(TrialSpec(task="wall", seed=7001, scene_form="family"), "go")
    assert body["scene"]["spec"] == make_variant("wall", 7001).model_dump(mode="json")
    assert body["options"]["seed"] == 7001
    assert (
        "--family wall --variants 2"
        in BenchConfig(
            planner="offline", tasks=("wall",), trials=2, seed_base=7000, workers=1, out="x", scene_form="family"
        ).command()
    )  # type: ignore[arg-type]


@pytest.mark.parametrize("deg", [30.0, 45.0, 60.0, 90.0, -60.0])
def test_turned_fixtures_keep_their_distance_to_the_object_and_leave_the_pad(deg: float) -> None:
    from adaptpnp.benchmarks.families import turn_fixtures
    from adaptpnp.geometry import yaw_of

    base = get("wall").make_scene(2001)
    turned = turn_fixtures(base, deg)
    card = np.asarray(base.object("card").pose.position[:2])
    for f in base.fixtures:
        g = next(t for t in turned.fixtures if t.name == f.name)
        if f.name == "pad":  # the target's support stays
            assert g.pose == f.pose
            continue
        before, after = np.asarray(f.pose.position[:2]) - card, np.asarray(g.pose.position[:2]) - card
        assert np.linalg.norm(after) == pytest.approx(np.linalg.norm(before))
        turn = math.degrees(math.atan2(after[1], after[0]) - math.atan2(before[1], before[0]))
        assert (turn - deg + 180) % 360 - 180 == pytest.approx(0.0, abs=1e-6)
        dyaw = math.degrees(yaw_of(g.pose.orientation) - yaw_of(f.pose.orientation))
        if f.name == "wall":
            assert (dyaw - deg + 180) % 360 - 180 == pytest.approx(0.0, abs=1e-6)
    assert turned.objects == base.objects and turned.target == base.target


def test_the_wall_family_turns_the_wall_about_the_card_within_its_range() -> None:
    """The task keeps the card's long axis within 30 degrees of square to the wall; the family turns the wall up to
    60 degrees more about the card, so some variants have the card lying up to 90 degrees off square."""
    from adaptpnp.geometry import yaw_of

    off = []
    for seed in range(7000, 7020):
        v = make_variant("wall", seed)
        wall = next(f for f in v.fixtures if f.name == "wall")
        rel = math.degrees(yaw_of(wall.pose.orientation) - yaw_of(v.object("card").pose.orientation))
        off.append(abs((rel % 180.0) - 90.0))  # 0: the card square to the wall
    assert max(off) <= 90.0 + 1e-6 and max(off) > 40.0 and min(off) < 30.0, off
