"""Ranking of feasible candidates (services/twin/ranking.py): the terms, their weights, the next-skill hook."""

from __future__ import annotations

import math

import pytest
from twin_factories import box_scene, push_request

from adaptpnp.contracts import PlanStep, Pose
from adaptpnp.geometry import quat_from_yaw
from services.twin.pipeline import sample
from services.twin.ranking import WEIGHTS, anchor_score, next_skill_score, rank, reach_score
from services.twin.scene import current_poses
from services.twin.types import SettleOutcome


def test_ranking_reports_its_terms_and_prefers_the_anchor() -> None:
    result = sample(push_request(position_radius_m=0.03, yaw_range_rad=0.4, top_k=4))
    assert len(result.candidates) == 4
    assert [c.index for c in result.candidates] == [0, 1, 2, 3]
    scores = [c.score for c in result.candidates]
    assert scores == sorted(scores, reverse=True)
    for c in result.candidates:
        assert set(c.scores) == {*WEIGHTS, "ik"}  # the weighted terms, and the IK check of the best few
        assert c.scores["ik"] == 1.0  # the Box scene's anchor is well within reach
        assert c.score == pytest.approx(sum(WEIGHTS[k] * c.scores[k] for k in WEIGHTS))
        assert all(0.0 <= v <= 1.0 for v in c.scores.values())
    assert result.candidates[0].sample_id == 0  # the anchor itself
    assert result.n_sampled == 64 and result.n_feasible == 64 and result.chunks == 4


def test_reach_falls_off_outside_the_panda_band() -> None:
    spec = box_scene()
    obj = spec.object("box")
    q = quat_from_yaw(0.0)
    assert reach_score(spec, obj, Pose(position=(0.5, 0.0, 0.03), orientation=q)) == 1.0
    assert reach_score(spec, obj, Pose(position=(0.15, 0.0, 0.03), orientation=q)) < 0.5
    assert reach_score(spec, obj, Pose(position=(0.95, 0.3, 0.03), orientation=q)) == 0.0


def test_anchor_term_is_symmetry_aware() -> None:
    req = push_request(anchor_yaw=0.2)
    obj = req.scene.object("box")
    current = current_poses(req)["box"]
    pos = req.anchor
    aligned = anchor_score(req, obj, current, Pose(position=pos, orientation=quat_from_yaw(0.2)))
    flipped = anchor_score(req, obj, current, Pose(position=pos, orientation=quat_from_yaw(0.2 + math.pi)))
    turned = anchor_score(req, obj, current, Pose(position=pos, orientation=quat_from_yaw(0.2 + math.pi / 2)))
    assert aligned == pytest.approx(1.0) and flipped == pytest.approx(1.0)
    assert turned < 0.01


def test_next_skill_hook_favours_an_overhang_before_a_grasp() -> None:
    spec = box_scene()
    req = push_request(spec, next_step=PlanStep(primitive="grasp", object="box"))
    obj = spec.object("box")
    x_edge = spec.table.center[0] + spec.table.size[0] / 2
    on_table = Pose(position=(0.5, 0.0, 0.03), orientation=quat_from_yaw(0.0))
    overhanging = Pose(position=(x_edge - 0.05, 0.0, 0.03), orientation=quat_from_yaw(0.0))  # 3 cm over the edge
    assert next_skill_score(req, obj, on_table) == 0.0
    assert next_skill_score(req, obj, overhanging) == pytest.approx(0.75)
    assert next_skill_score(push_request(spec), obj, on_table) == 1.0
    ranked = rank(req, [SettleOutcome(sample_id=0, pose=on_table), SettleOutcome(sample_id=1, pose=overhanging)])
    by_id = {r.sample_id: r for r in ranked}
    assert by_id[0].scores["next_skill"] == 0.0
    assert by_id[1].scores["next_skill"] == pytest.approx(0.75)
