"""Push sub-goals against a turned wall (issue 12): a card lying across the chamfer's face (the wall turned 60-90
degrees about it) is offered with its long side leading up the face too, so it stands higher above the wall's top;
a card whose long side already leads keeps only that."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from adaptpnp.benchmarks import get
from adaptpnp.benchmarks.families import turn_fixtures
from adaptpnp.camera import back_project
from adaptpnp.contracts.grounding import GroundRequest
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import box_corners, quat_to_matrix
from adaptpnp.sim.render import observe
from adaptpnp.sim.world import World
from services.planner.offline.grounding import offline_ground
from services.twin.fixtures import faces_for, generate_against, leading_axes


def turned_request(seed: int, deg: float) -> SampleRequest:
    """The Wall scene's push onto the wall, the wall and chamfer turned ``deg`` about the card, anchored where the
    gateway grounds it."""
    spec = turn_fixtures(get("wall").make_scene(seed), deg)
    world = World(spec)
    try:
        obs = observe(world)
    finally:
        world.close()
    plan = importlib.import_module("adaptpnp.benchmarks.wall").oracle_plan(obs.description)
    step, nxt = plan.steps[0], plan.steps[1]
    answer = offline_ground(
        GroundRequest(instruction="go", step=step, observation=obs.model_copy(update={"depth": None}))
    )
    anchor = tuple(float(c) for c in back_project(obs, answer.pixel, answer.view))
    return SampleRequest(
        scene=spec, object_poses=obs.object_poses, step=step, next_step=nxt, anchor=anchor, seed=seed, render=False
    )


@pytest.mark.parametrize(("seed", "deg"), [(2000, 60.0), (2001, -60.0), (2002, 90.0), (2001, -90.0)])
def test_a_card_across_a_turned_wall_is_offered_long_side_up_too(seed: int, deg: float) -> None:
    request = turned_request(seed, deg)
    card = request.object_poses["card"]
    faces = [f for f in faces_for(request, "wall", card.position) if f.up[2] >= 0.05]
    assert faces
    size = request.scene.object("card").size
    placed = generate_against(request, list(range(2 * len(faces))), "wall")
    assert placed is not None
    ups = []
    for pl in placed:
        m = quat_to_matrix(pl.orientation)
        face = min(faces, key=lambda f: abs(float(m[:, 2] @ f.normal) + 1.0))  # the face the card lies on
        ups.append(int(np.argmax([abs(float(m[:, j] @ face.up)) for j in range(3)])))
    # the most aligned axis runs up the face in the first candidate; the long one (body x, 12 cm) in some
    assert 0 in ups and leading_axes(card.orientation, faces[0], size)[0] == ups[0]
    if ups[0] == 1:  # lying across the face: the long side leading stands it higher
        long_up = next(pl for pl, u in zip(placed, ups, strict=True) if u == 0)
        top = float(box_corners(long_up.position, long_up.orientation, size)[:, 2].max())
        assert top > float(box_corners(placed[0].position, placed[0].orientation, size)[:, 2].max()) + 0.02


def test_a_card_pushed_along_its_long_axis_keeps_only_that_axis_leading() -> None:
    request = turned_request(2000, 0.0)  # the task's own wall: the card's long axis within 30 degrees of the push
    card = request.object_poses["card"]
    faces = [f for f in faces_for(request, "wall", card.position) if f.up[2] >= 0.05]
    assert [leading_axes(card.orientation, f, request.scene.object("card").size) for f in faces] == [[0]]
