"""moveto sub-goals: stable placements of the held object, whatever orientation it is held in."""

from __future__ import annotations

import math

import pytest

from adaptpnp.benchmarks import get
from adaptpnp.benchmarks.wall import CARD_SIZE, push_subgoal
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.plan import PlanStep, Primitive
from adaptpnp.contracts.scene import ObjectSpec, Shape
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import angle_between, box_corners, up_in_body, yaw_of
from services.twin.moveto_sampler import generate_moveto, resting_orientations
from services.twin.pipeline import sample


def _request(card_pose, seed: int = 0, n: int = 16) -> SampleRequest:
    spec = get("wall").make_scene(seed)
    target = spec.target.pose
    assert target is not None
    return SampleRequest(
        scene=spec,
        object_poses={"card": card_pose},
        step=PlanStep(primitive=Primitive.moveto, object="card", params={"place": "target"}),
        anchor=tuple(target.position),
        anchor_yaw=yaw_of(target.orientation),
        n_candidates=n,
        render=False,
        seed=seed,
    )


def test_resting_orientations_of_a_box_are_its_six_faces_broadest_first() -> None:
    card = get("wall").make_scene(0).object("card")
    rows = resting_orientations(card)
    assert [round(h, 4) for h, _ in rows] == [round(CARD_SIZE[2] / 2, 4)] * 2 + [0.04] * 2 + [0.06] * 2
    for h, q in rows:
        corners = box_corners((0.0, 0.0, 0.0), q, card.size)
        assert -float(corners[:, 2].min()) == pytest.approx(h, abs=1e-9)  # resting on a face: flat bottom
        assert sum(abs(float(c) + h) < 1e-9 for c in corners[:, 2]) == 4


def test_resting_orientations_of_a_cylinder_are_its_ends_and_its_side() -> None:
    can = ObjectSpec(
        name="can", shape=Shape.cylinder, size=(0.06, 0.06, 0.12), mass=0.2, pose=Pose(position=(0.4, 0.0, 0.06))
    )
    heights = sorted(round(h, 3) for h, _ in resting_orientations(can))
    assert heights == [0.03, 0.06, 0.06]


def test_a_card_held_tilted_is_placed_flat_on_its_broad_faces_at_the_anchor() -> None:
    held = push_subgoal(0.45)  # leaning 60 degrees, as it is held after the grasp off the wall
    request = _request(held)
    placed = generate_moveto(request, list(range(8)))
    flat_up = (0.0, 0.0, 1.0)
    for pl in placed:
        up = up_in_body(pl.orientation)
        # the body's up direction is +-z of the card: a broad face down
        assert abs(abs(float(up[2])) - 1.0) < 1e-6
        assert pl.position[2] == pytest.approx(CARD_SIZE[2] / 2, abs=1e-6)
    assert placed[0].position[:2] == pytest.approx(request.anchor[:2])
    result = sample(request)
    assert result.n_feasible >= 12  # placements on the table settle (on the tilted face they would all topple)
    best = result.candidates[0].pose
    assert math.degrees(angle_between(up_in_body(best.orientation), up_in_body((0, 0, 0, 1)))) in (
        pytest.approx(0.0, abs=1.0),
        pytest.approx(180.0, abs=1.0),
    )
    del flat_up


def test_a_card_lying_on_a_face_keeps_that_face() -> None:
    spec = get("wall").make_scene(1)
    lying = spec.object("card").pose
    placed = generate_moveto(_request(lying, seed=1), [0, 1, 2])
    for pl in placed:
        assert math.degrees(angle_between(up_in_body(pl.orientation), up_in_body(lying.orientation))) < 1e-6
