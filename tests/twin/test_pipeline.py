"""The sampling pipeline (services/twin/pipeline.py): deterministic whatever the chunking, merging checked, no
feasible candidate an error with the counts."""

from __future__ import annotations

import math

import pytest
from twin_factories import clutter_scene, edge_scene, push_request

from adaptpnp.contracts import ErrorCode
from adaptpnp.geometry import quat_angle_acos
from services.twin.pipeline import InlineRunner, evaluate_all, make_chunks, merge, sample
from services.twin.types import SampleEvaluation, TwinError
from services.twin.world_cache import WorldCache

POSITION_TOL_M = 1e-6
ANGLE_TOL_RAD = 1e-6


def _assert_same_outcomes(a: SampleEvaluation, b: SampleEvaluation) -> None:
    assert [o.sample_id for o in a.outcomes] == [o.sample_id for o in b.outcomes]
    for x, y in zip(a.outcomes, b.outcomes, strict=True):
        assert x.reason == y.reason
        if x.pose is not None:
            assert y.pose is not None
            assert math.dist(x.pose.position, y.pose.position) <= POSITION_TOL_M
            assert quat_angle_acos(x.pose.orientation, y.pose.orientation) <= ANGLE_TOL_RAD


def test_same_seed_same_candidates_whatever_the_chunking() -> None:
    spec = clutter_scene()
    base = push_request(spec, n_candidates=64, position_radius_m=0.04, yaw_range_rad=0.6)
    runs = {size: evaluate_all(base.model_copy(update={"chunk_size": size})) for size in (1, 7, 64)}
    assert [len(r.chunks) for r in runs.values()] == [64, 10, 1]
    _assert_same_outcomes(runs[1], runs[7])
    _assert_same_outcomes(runs[1], runs[64])
    # a fresh cache (fresh worlds) and a second run in the same worlds agree too
    _assert_same_outcomes(runs[7], evaluate_all(base.model_copy(update={"chunk_size": 7}), InlineRunner(WorldCache())))
    picked = [sample(base.model_copy(update={"chunk_size": s})) for s in (1, 7, 64)]
    ids = [[c.sample_id for c in r.candidates] for r in picked]
    assert ids[0] == ids[1] == ids[2]
    assert picked[0].candidates == picked[1].candidates == picked[2].candidates


def test_different_seeds_give_different_candidates() -> None:
    a = sample(push_request(seed=1, position_radius_m=0.03))
    b = sample(push_request(seed=2, position_radius_m=0.03))
    assert [c.pose.position for c in a.candidates[1:]] != [c.pose.position for c in b.candidates[1:]]


def test_no_feasible_candidate_is_an_error_with_the_rejection_counts() -> None:
    spec = edge_scene()
    req = push_request(spec, anchor=(0.30, 0.40, 0.0), position_radius_m=0.01, n_candidates=16)  # into the pole
    with pytest.raises(TwinError) as err:
        sample(req)
    assert err.value.code is ErrorCode.no_feasible_subgoal
    assert err.value.status == 422
    assert "interpenetrating: 16" in err.value.message


def test_chunks_cover_every_id_once() -> None:
    chunks = make_chunks(10, 4)
    assert chunks == [[0, 1, 2, 3], [4, 5, 6, 7], [8, 9]]
    req = push_request(n_candidates=10)
    results = InlineRunner().run(req, chunks)
    with pytest.raises(TwinError, match="exactly once"):
        merge(req, [*results, results[0]])
    with pytest.raises(TwinError, match="missing"):
        merge(req, results[1:])
