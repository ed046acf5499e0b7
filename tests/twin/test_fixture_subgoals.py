"""Push sub-goals against fixtures: candidates laid on the fixture's faces settle resting on/against it.

The anchor is where the gateway grounds ``push(card, place=<fixture>)``: the offline grounding's pixel on an
observation of the task scene, back-projected through the depth image as the gateway loop does.
"""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest

from adaptpnp.benchmarks import get
from adaptpnp.benchmarks.slope import RAMP_ANGLE_RAD, RAMP_HEIGHT_M
from adaptpnp.benchmarks.wall import CARD_SIZE, CHAMFER_ANGLE_RAD
from adaptpnp.camera import back_project
from adaptpnp.contracts.grounding import GroundRequest
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import angle_between, box_corners, up_in_body
from adaptpnp.sim.render import observe
from adaptpnp.sim.world import World
from services.planner.offline.grounding import offline_ground
from services.twin.fixtures import against_orientation, faces_for, fixture_group, generate_against
from services.twin.generators import generate_push
from services.twin.pipeline import evaluate_chunk, make_chunks, merge, sample
from services.twin.types import TwinError
from services.twin.validation import validate_request

PLACES = {"wall": "wall", "slope": "ramp", "slot": "slot"}


def grounded_request(task_name: str, seed: int, **overrides: object) -> SampleRequest:
    """The push request of the task's oracle plan, anchored where the gateway grounds it."""
    task = get(task_name)
    spec = task.make_scene(seed)
    world = World(spec)
    try:
        obs = observe(world)
    finally:
        world.close()
    plan = importlib.import_module(f"adaptpnp.benchmarks.{task_name}").oracle_plan(obs.description)
    step, nxt = plan.steps[0], plan.steps[1]
    assert step.params["place"] == PLACES[task_name]
    answer = offline_ground(
        GroundRequest(instruction=task.instruction, step=step, observation=obs.model_copy(update={"depth": None}))
    )
    anchor = tuple(float(c) for c in back_project(obs, answer.pixel))
    fields = dict(
        scene=spec, object_poses=obs.object_poses, step=step, next_step=nxt, anchor=anchor, seed=seed, render=False
    )
    fields.update(overrides)
    return SampleRequest(**fields)


@pytest.mark.parametrize("task_name", ["wall", "slope", "slot"])
@pytest.mark.parametrize("seed", range(3))
def test_grounded_push_yields_candidates_resting_against_the_fixture(task_name: str, seed: int) -> None:
    request = grounded_request(task_name, seed)
    result = sample(request)
    assert result.n_feasible >= 4
    group = fixture_group(request.scene, PLACES[task_name])
    card = request.scene.object("card")
    flat = request.object_poses["card"].orientation
    for c in result.candidates:
        assert c.scores["fixture"] == 1.0
        tilt = math.degrees(angle_between(up_in_body(c.pose.orientation), up_in_body(flat)))
        lowest = float(box_corners(c.pose.position, c.pose.orientation, card.size)[:, 2].min())
        if task_name == "wall":
            assert lowest <= 0.005  # at table level, leaning on the chamfer, not on top of the wall
            assert 30.0 < tilt < 65.0
        elif task_name == "slope":
            assert abs(tilt - math.degrees(RAMP_ANGLE_RAD)) < 3.0  # lying on the ramp ...
            assert lowest < RAMP_HEIGHT_M  # ... not over its top
        else:
            assert c.pose.position[0] > 0.62 and c.pose.position[2] < 0.0  # dropped into the slot ...
            assert tilt > 40.0  # ... standing or leaning back on the table's edge in it
            if c.index == 0:
                assert tilt == pytest.approx(90.0, abs=3.0)  # upright against the table's face, as the push leaves it
    best = result.candidates[0]
    assert best.scores["grasp"] > 0.0  # the next skill's grasp checked and found room
    assert group  # the named fixture exists


def test_wall_faces_are_the_chamfer_and_the_card_is_laid_on_it_long_axis_up() -> None:
    request = grounded_request("wall", 0)
    card = request.object_poses["card"]
    faces = faces_for(request, "wall", card.position)
    assert [f.fixture for f in faces] == ["chamfer"]  # the wall's own face is behind the chamfer, its top is flat
    face = faces[0]
    assert face.normal[1] < 0 and face.normal[2] == pytest.approx(math.cos(CHAMFER_ANGLE_RAD), abs=1e-6)
    rot = against_orientation(card.orientation, face)
    assert np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) and np.linalg.det(rot) == pytest.approx(1.0)
    # the card's down face (body -z while it lies flat) now lies on the chamfer; its long axis runs up it
    assert np.allclose(rot @ np.array([0.0, 0.0, -1.0]), -face.normal, atol=1e-9)
    assert abs(float((rot @ np.array([1.0, 0.0, 0.0])) @ face.up)) == pytest.approx(1.0, abs=1e-9)
    placed = generate_against(request, [0, 1, 2], "wall")
    assert placed is not None and [pl.sample_id for pl in placed] == [0, 1, 2]
    again = generate_against(request, [2, 0], "wall")
    assert again is not None and again[0] == placed[2] and again[1] == placed[0]
    lowest = float(box_corners(placed[0].position, placed[0].orientation, CARD_SIZE)[:, 2].min())
    assert lowest == pytest.approx(0.0, abs=0.001)  # its low edge on the table at the chamfer's foot


def test_slot_faces_include_the_table_face_the_card_comes_to_stand_against() -> None:
    request = grounded_request("slot", 0)
    faces = faces_for(request, "slot", request.object_poses["card"].position)
    table = [f for f in faces if f.fixture == "table"]
    assert len(table) == 1 and table[0].normal[0] == pytest.approx(1.0)  # the edge at x = 0.62 m, facing the slot
    assert any(f.fixture == "slot" for f in faces)  # and the backstop's face


def test_push_without_a_fixture_face_near_the_anchor_samples_on_the_table() -> None:
    request = grounded_request("wall", 0)
    far = request.model_copy(update={"anchor": (0.30, -0.25, 0.0)})
    assert faces_for(far, "wall", request.object_poses["card"].position) == []
    placed = generate_push(far, [0, 1])
    z = request.object_poses["card"].position[2]
    assert all(pl.position[2] == pytest.approx(z, abs=1e-6) for pl in placed)  # flat, on the table (SE(2))


def test_fixture_candidates_are_the_same_whatever_the_chunking() -> None:
    request = grounded_request("slot", 0, n_candidates=12)
    whole = merge(request, [evaluate_chunk(request, list(range(12)))])
    parts = merge(request, [evaluate_chunk(request, ids) for ids in reversed(make_chunks(12, 5))])
    for a, b in zip(whole.outcomes, parts.outcomes, strict=True):
        assert (a.reason, a.contacts, a.lift_m) == (b.reason, b.contacts, b.lift_m)
        if a.pose is not None:
            assert b.pose is not None
            assert math.dist(a.pose.position, b.pose.position) < 1e-6


def test_anchor_over_a_fixture_footprint_is_accepted_and_off_everything_is_not() -> None:
    request = grounded_request("slot", 0)
    assert request.anchor[0] > 0.62  # past the table edge, over the slot floor
    validate_request(request)
    with pytest.raises(TwinError, match="not above the support surface"):
        validate_request(request.model_copy(update={"anchor": (0.80, 0.0, -0.06)}))
    with pytest.raises(TwinError, match="below the top of fixture 'slot_floor'"):
        validate_request(request.model_copy(update={"anchor": (0.64, 0.0, -0.2)}))
