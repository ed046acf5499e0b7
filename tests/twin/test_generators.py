"""Candidate generation (services/twin/generators.py and the samplers it dispatches to): seeded, the same whatever
the chunk, on the right faces."""

from __future__ import annotations

import math

import numpy as np
import pytest
from twin_factories import box_scene, push_request

from adaptpnp.contracts import PlanStep, Pose
from adaptpnp.contracts.plan import NEEDS_SUBGOAL
from adaptpnp.geometry import heading_of, quat_from_axis_angle, quat_from_yaw, quat_multiply, quat_to_matrix, yaw_of
from adaptpnp.sim.world import World
from services.twin.generators import GENERATORS, generate
from services.twin.pipeline import evaluate_all, sample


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


def test_every_primitive_that_needs_a_subgoal_has_a_generator() -> None:
    # validation checks the primitive against NEEDS_SUBGOAL, generation dispatches on GENERATORS: the same set
    assert set(GENERATORS) == NEEDS_SUBGOAL
