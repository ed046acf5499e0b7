"""Settle-and-filter (services/twin/settle.py): feasible candidates are at rest, infeasible ones get their reason."""

from __future__ import annotations

import math

import pytest
from twin_factories import clutter_scene, edge_scene, push_request

from adaptpnp.geometry import quat_angle_acos, quat_from_axis_angle, quat_from_yaw
from adaptpnp.sim.world import World
from services.twin.pipeline import evaluate_all
from services.twin.scene import current_poses
from services.twin.settle import TwinWorld
from services.twin.types import Placement


def test_feasible_candidates_stay_put_when_resimulated_from_scratch() -> None:
    spec = clutter_scene()
    req = push_request(spec, n_candidates=48, position_radius_m=0.05, yaw_range_rad=1.0, seed=11)
    evaluation = evaluate_all(req)
    feasible = evaluation.feasible
    assert len(feasible) >= 40
    current = current_poses(req)
    with World(spec) as world:  # a fresh world, not the sampler's cached one
        for o in feasible:
            assert o.pose is not None
            world.set_object_poses({**current, "box": o.pose})
            world.step(240)  # one simulated second
            after = world.get_pose("box")
            moved = math.dist(after.position, o.pose.position)
            turned = math.degrees(quat_angle_acos(after.orientation, o.pose.orientation))
            assert moved < 0.002, f"candidate {o.sample_id} moved {1000 * moved:.2f} mm"
            assert turned < 1.0, f"candidate {o.sample_id} turned {turned:.2f} deg"


def test_candidate_off_the_table_edge_falls_off_and_inside_it_stays() -> None:
    spec = edge_scene()
    world = TwinWorld(spec)
    try:
        current = {o.name: o.pose for o in spec.objects}
        x_edge = spec.table.center[0] + spec.table.size[0] / 2
        q = quat_from_yaw(0.0)
        off = world.evaluate("box", Placement(0, (x_edge + 0.03, 0.0, 0.03), q), current)
        assert off.reason == "fell_off"
        overhang = world.evaluate("box", Placement(1, (x_edge - 0.02, 0.0, 0.03), q), current)
        assert overhang.reason is None  # centre of mass over the table: a stable overhang, as for a grasp
        assert overhang.pose is not None and overhang.pose.position[0] == pytest.approx(x_edge - 0.02, abs=0.002)
    finally:
        world.close()
    # through a request: a disc straddling the edge loses the candidates whose centre is past it
    req = push_request(spec, anchor=(x_edge - 0.01, 0.0, 0.0), position_radius_m=0.05, n_candidates=64)
    evaluation = evaluate_all(req)
    assert evaluation.rejected.get("fell_off", 0) > 5
    assert all(o.pose is not None and o.pose.position[0] < x_edge for o in evaluation.feasible)


def test_candidate_overlapping_an_object_is_interpenetrating_and_one_overlapping_a_fixture_is_lifted() -> None:
    spec = edge_scene()
    world = TwinWorld(spec)
    try:
        current = {o.name: o.pose for o in spec.objects}
        hit = world.evaluate("box", Placement(0, (0.30, 0.40, 0.03), quat_from_yaw(0.0)), current)
        assert hit.reason == "interpenetrating"  # into the movable pole
        climbed = world.evaluate("box", Placement(0, (0.60, 0.30, 0.03), quat_from_yaw(0.0)), current)
        assert climbed.lift_m == pytest.approx(0.08, abs=0.006)  # lifted clear of the 8 cm block ...
        assert climbed.reason is None and climbed.contacts == ["block"]  # ... and settled on it
        near = world.evaluate("box", Placement(1, (0.60, 0.18, 0.03), quat_from_yaw(0.0)), current)
        assert near.reason is None and near.lift_m == 0.0  # 1 cm clear of the block
        assert near.contacts == []
        tilted = quat_from_axis_angle((1, 0, 0), math.radians(25))
        pole = world.evaluate("pole", Placement(2, (0.30, 0.40, 0.10), tilted), current)
        assert pole.reason == "toppled"
    finally:
        world.close()
