"""Reach decides the offline planner's table-edge place: the nearest edge point the arm can reach, not just the
nearest edge."""

from __future__ import annotations

import math

from adaptpnp.benchmarks import get
from adaptpnp.contracts import SceneSpec
from adaptpnp.sim.render import describe
from adaptpnp.sim.world import World
from services.planner.offline.grounding import EDGE_REACH_M, robot_base_xy, table_edge_region
from services.planner.offline.scene_facts import Scene


def edge_of(spec: SceneSpec):
    with World(spec) as world:
        d = describe(world)
    obj = next(b for b in d.bodies if b.name == d.target_object)
    region = table_edge_region(Scene(d, obj, [], []))
    bx, by = robot_base_xy(d)
    return region, math.hypot(region.anchor[0] - bx, region.anchor[1] - by)


def test_a_far_nearest_edge_gives_way_to_the_nearest_reachable_edge_point() -> None:
    data = get("box").make_scene(0).model_dump(mode="json")
    data["table"] = {"center": [0.6, 0.0], "size": [0.9, 1.2]}  # far edge at x = 1.05 m, beyond reach
    data["objects"][0]["pose"] = {"position": [0.95, 0.1, 0.045]}
    data["target"]["pose"]["position"] = [0.6, 0.1, 0.045]
    region, dist = edge_of(SceneSpec.model_validate(data))
    assert dist <= EDGE_REACH_M + 1e-6
    assert "+y edge" in region.text  # +x is 0.10 m away but 1.04 m from the base; +y, slid toward the base, is next
    assert "beyond the arm's" in region.reasoning


def test_the_benchmark_edge_task_keeps_its_edge() -> None:
    for seed in (2000, 2003, 2007):
        region, dist = edge_of(get("edge").make_scene(seed))
        assert dist <= EDGE_REACH_M and "the edge point straight across from its centre" in region.reasoning
