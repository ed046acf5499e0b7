"""Push sub-goals against fixtures: candidates overlapping a fixture are lifted clear and settle on/against it.

The anchor is where the gateway grounds ``push(card, place=<fixture>)``: the offline grounding's pixel on an
observation of the task scene, back-projected through the depth image as the gateway loop does.
"""

from __future__ import annotations

import importlib
import math

import pytest

from adaptpnp.benchmarks import get
from adaptpnp.contracts.grounding import GroundRequest
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import box_corners
from adaptpnp.sim.render import observe
from adaptpnp.sim.world import World
from services.gateway.loop import back_project
from services.planner.backends.offline import offline_ground
from services.twin.ranking import fixture_group
from services.twin.sampler import (
    TwinError,
    _angle_between,
    _up_in_body,
    evaluate_chunk,
    make_chunks,
    merge,
    sample,
    validate_request,
)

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
@pytest.mark.parametrize("seed", range(5))
def test_grounded_push_yields_candidates_resting_against_the_fixture(task_name: str, seed: int) -> None:
    request = grounded_request(task_name, seed)
    result = sample(request)
    assert result.n_feasible >= 4
    group = fixture_group(request.scene, PLACES[task_name])
    card = request.scene.object("card")
    flat = request.object_poses["card"].orientation
    for c in result.candidates:
        assert c.scores["fixture"] == 1.0
        tilt = math.degrees(_angle_between(_up_in_body(c.pose.orientation), _up_in_body(flat)))
        lowest = float(box_corners(c.pose.position, c.pose.orientation, card.size)[:, 2].min())
        assert lowest <= 0.005  # at table level (or below it, in the slot), not on top of the fixture
        if c.index > 0:
            continue  # the best one has the shape the push aims at
        if task_name == "slot":
            assert c.pose.position[0] > 0.62 and c.pose.position[2] < 0.0  # dropped into the slot ...
            assert tilt > 60.0  # ... standing in it
        else:
            assert 8.0 < tilt < 70.0  # leaning on the chamfer / lying partly up the ramp
    assert group  # the named fixture exists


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
