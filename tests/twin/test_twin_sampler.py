"""The twin's sampler: seeded generation, settling, feasibility filtering, ranking, clear errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from twin_factories import box_scene, clutter_scene, edge_scene, push_request

from adaptpnp.contracts import ErrorCode, PlanStep, Pose
from adaptpnp.geometry import heading_of, quat_from_axis_angle, quat_from_yaw, quat_multiply, quat_to_matrix, yaw_of
from adaptpnp.sim.world import World
from services.twin.generators import generate
from services.twin.pipeline import InlineRunner, evaluate_all, evaluate_chunk, make_chunks, merge, sample
from services.twin.ranking import WEIGHTS, anchor_score, next_skill_score, rank, reach_score
from services.twin.scene import current_poses
from services.twin.settle import TwinWorld
from services.twin.types import Placement, SampleEvaluation, SettleOutcome, TwinError
from services.twin.world_cache import WorldCache

POSITION_TOL_M = 1e-6
ANGLE_TOL_RAD = 1e-6


def _quat_angle(a, b) -> float:
    return 2 * math.acos(min(1.0, abs(float(np.dot(a, b)))))


# -- generation ------------------------------------------------------------------------------------


def test_candidate_zero_is_the_anchor_and_candidates_do_not_depend_on_the_chunk() -> None:
    req = push_request(anchor_yaw=0.4, position_radius_m=0.03, yaw_range_rad=0.2)
    whole = generate(req, range(20))
    assert whole[0].position[:2] == pytest.approx(req.anchor[:2], abs=1e-12)
    assert yaw_of(whole[0].orientation) == pytest.approx(0.4, abs=1e-9)
    for k in (0, 5, 19):
        assert generate(req, [k])[0] == whole[k]
    for c in whole:
        assert math.dist(c.position[:2], req.anchor[:2]) <= 0.03 + 1e-12
        assert abs(yaw_of(c.orientation) - 0.4) <= 0.2 + 1e-9
        assert c.position[2] == pytest.approx(0.03, abs=1e-9)  # the box's half height above the table top
    assert len({c.position for c in whole}) == 20
    other_seed = generate(req.model_copy(update={"seed": 8}), range(1, 20))
    assert all(a.position != b.position for a, b in zip(whole[1:], other_seed, strict=True))


def test_generation_keeps_the_resting_face_and_the_height_above_the_support() -> None:
    spec = box_scene()
    # the box standing on its 0.06 x 0.12 end: body x axis vertical, centre 8 cm above the table
    standing = quat_multiply(quat_from_yaw(0.3), quat_from_axis_angle((0, 1, 0), math.pi / 2))
    req = push_request(
        spec, object_poses={"box": Pose(position=(0.4, -0.1, 0.0805), orientation=standing)}, anchor_yaw=-0.5
    )
    up_before = quat_to_matrix(standing)[2, :]
    for c in generate(req, range(16)):
        assert quat_to_matrix(c.orientation)[2, :] == pytest.approx(up_before, abs=1e-9)  # same face down
        assert c.position[2] == pytest.approx(0.08, abs=1e-9)  # half of 0.16 m: resting, not 0.5 mm floating
        assert abs(math.remainder(heading_of(c.orientation) + 0.5, 2 * math.pi)) <= req.yaw_range_rad + 1e-9


def test_rotate_tips_the_object_onto_a_neighbouring_face() -> None:
    spec = box_scene()
    current = spec.object("box").pose
    req = push_request(
        spec, step=PlanStep(primitive="rotate", object="box"), anchor=current.position, n_candidates=32, seed=3
    )
    placements = generate(req, range(32))
    up_now = quat_to_matrix(current.orientation)[2, :]
    downs = set()
    for c in placements:
        up = quat_to_matrix(c.orientation)[2, :]
        assert abs(float(np.dot(up, up_now))) < 1e-9  # a face at 90 degrees to the one down now
        downs.add(tuple(np.round(up, 6)))
        half = 0.5 * abs(spec.object("box").size[int(np.argmax(np.abs(up)))])
        assert c.position[2] == pytest.approx(half, abs=1e-9)
    assert len(downs) == 4  # tipped about each of the four support edges
    for c in placements[:4]:
        assert c.position[:2] == pytest.approx(req.anchor[:2], abs=1e-12)
    evaluation = evaluate_all(req)
    assert len(evaluation.feasible) >= 24  # standing on a long side is stable
    with World(spec) as world:
        for o in evaluation.feasible[:8]:
            assert o.pose is not None
            world.set_object_poses({"box": o.pose})
            world.step(240)
            assert math.dist(world.get_pose("box").position, o.pose.position) < 0.002
    result = sample(req)
    assert result.candidates and all(c.scores["anchor"] > 0 for c in result.candidates)


def test_moveto_samples_stable_placements_on_the_current_face() -> None:
    req = push_request(step=PlanStep(primitive="moveto", object="box"))
    assert generate(req, range(8)) == generate(push_request(), range(8))


# -- determinism -----------------------------------------------------------------------------------


def _assert_same_outcomes(a: SampleEvaluation, b: SampleEvaluation) -> None:
    assert [o.sample_id for o in a.outcomes] == [o.sample_id for o in b.outcomes]
    for x, y in zip(a.outcomes, b.outcomes, strict=True):
        assert x.reason == y.reason
        if x.pose is not None:
            assert y.pose is not None
            assert math.dist(x.pose.position, y.pose.position) <= POSITION_TOL_M
            assert _quat_angle(x.pose.orientation, y.pose.orientation) <= ANGLE_TOL_RAD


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


# -- settling and feasibility ----------------------------------------------------------------------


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
            turned = math.degrees(_quat_angle(after.orientation, o.pose.orientation))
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


def test_no_feasible_candidate_is_an_error_with_the_rejection_counts() -> None:
    spec = edge_scene()
    req = push_request(spec, anchor=(0.30, 0.40, 0.0), position_radius_m=0.01, n_candidates=16)  # into the pole
    with pytest.raises(TwinError) as err:
        sample(req)
    assert err.value.code is ErrorCode.no_feasible_subgoal
    assert err.value.status == 422
    assert "interpenetrating: 16" in err.value.message


# -- ranking ---------------------------------------------------------------------------------------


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


# -- bad requests ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "needle"),
    [
        ({"step": PlanStep(primitive="push", object="ghost")}, "unknown object 'ghost'"),
        ({"step": PlanStep(primitive="push")}, "names no object"),
        ({"anchor": (2.0, 0.0, 0.0)}, "not above the support surface"),
        ({"anchor": (0.5, 0.0, -0.3)}, "below the table top"),
        ({"anchor": (0.5, 0.0, 1.5)}, "no support surface near the point"),
        ({"object_poses": {"wall": Pose(position=(0.5, 0.0, 0.03))}}, "not movable objects"),
        ({"step": PlanStep(primitive="release")}, "samples no sub-goals for primitive 'release'"),
        ({"step": PlanStep(primitive="grasp", object="box")}, "samples no sub-goals for primitive 'grasp'"),
    ],
)
def test_bad_requests_fail_clearly(overrides: dict, needle: str) -> None:
    req = push_request(**overrides)
    with pytest.raises(TwinError) as err:
        sample(req)
    assert err.value.code is ErrorCode.invalid_request
    assert err.value.status == 422
    assert needle in err.value.message
    with pytest.raises(TwinError):
        evaluate_chunk(req, [0])


# -- world cache -----------------------------------------------------------------------------------


def test_worlds_are_reused_per_scene_and_evicted_least_recently_used() -> None:
    cache = WorldCache(maxsize=2)
    a, b, c = box_scene(0), box_scene(1), box_scene(2)
    wa = cache.get(a)
    assert cache.get(a) is wa and cache.builds == 1
    cache.get(b)
    cache.get(c)  # evicts a
    assert len(cache) == 2 and wa.client == -1
    assert cache.get(a) is not wa and cache.builds == 4
    cache.clear()
    assert len(cache) == 0


def test_chunks_cover_every_id_once() -> None:
    chunks = make_chunks(10, 4)
    assert chunks == [[0, 1, 2, 3], [4, 5, 6, 7], [8, 9]]
    req = push_request(n_candidates=10)
    results = InlineRunner().run(req, chunks)
    with pytest.raises(TwinError, match="exactly once"):
        merge(req, [*results, results[0]])
    with pytest.raises(TwinError, match="missing"):
        merge(req, results[1:])
