"""Pushing around a wall end to end through the API (embedded stack, offline planner): a generated scene
(:func:`adaptpnp.benchmarks.families.detour_scene`) with a box too wide to grasp and a wall across the straight way
to its target. The first plan's grasp finds nothing; the next pushes the box from waypoint to waypoint round the
wall, then to the target, and the task's criterion (3 cm, 10 degrees) is met."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

from adaptpnp.benchmarks.families import detour_scene

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    from adaptpnp_cli.embedded import EmbeddedStack

    with EmbeddedStack(tmp_path_factory.mktemp("around-artifacts"), planner_backend="offline") as s:
        yield s


def test_a_box_behind_a_wall_is_pushed_round_it_to_the_target(stack: Any) -> None:
    spec = detour_scene("wall", 2002)
    body = {
        "instruction": "Move the box to the translucent target pose.",
        "scene": {"spec": spec.model_dump(mode="json")},
        "options": {"seed": 2000},
    }
    task = stack.run(stack.submit(body))
    r = task.result
    assert r is not None and r.success, r.message if r else task.error
    assert r.position_error_m is not None and r.position_error_m <= spec.target.tolerances.position_m
    assert r.orientation_error_deg is not None and r.orientation_error_deg <= spec.target.tolerances.orientation_deg
    plans = [j.summary.get("plan", []) for j in stack.jobs(task.id) if j.kind.value == "plan"]
    assert plans[0][0].startswith("grasp(box")
    last = plans[-1]
    assert len(last) >= 2 and all(p.startswith("push(box, place=waypoint") for p in last[:-1]), last
    assert last[-1].startswith("push(box, place=target"), last
