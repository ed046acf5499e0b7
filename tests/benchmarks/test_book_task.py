"""The Book task: a book boxed in by its neighbours on a shelf; rotate it out, then pick and place it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptpnp.benchmarks import book as book_task
from adaptpnp.benchmarks import get, names
from adaptpnp.contracts.common import ErrorCode
from adaptpnp.contracts.execution import EpisodeCreate, StepRequest
from adaptpnp.contracts.plan import PlanStep, Primitive
from adaptpnp.geometry import heading_of, quat_to_matrix, rotate, yaw_of
from services.executor.arm import MAX_APERTURE_M
from services.executor.episodes import EpisodeManager
from services.twin.world_cache import WorldCache
from tests.benchmarks.oracle_driver import description_of, run_oracle


def _grasp(spec, seed: int):  # type: ignore[no-untyped-def]
    manager = EpisodeManager(max_episodes=1)
    try:
        manager.create(EpisodeCreate(episode_id="direct", scene=spec, seed=seed))
        before = manager.observation("direct", depth=False).object_poses["book"]
        fb = manager.execute(
            "direct", StepRequest(step_id="g", step=PlanStep(primitive=Primitive.grasp, object="book"), subgoal=before)
        )
        after = manager.observation("direct", depth=False).object_poses["book"]
    finally:
        manager.close()
    return fb, before, after


def test_book_is_registered_reproducible_and_randomised_within_the_shelf() -> None:
    assert "book" in names()
    specs = [get("book").make_scene(s) for s in range(10)]
    assert get("book").make_scene(3) == specs[3]
    xs = [s.objects[0].pose.position[0] for s in specs]
    yaws = [math.degrees(heading_of(s.objects[0].pose.orientation)) for s in specs]
    assert max(abs(x - book_task.SHELF_CENTER[0]) for x in xs) <= 0.05 and np.ptp(xs) > 0.02
    assert max(abs(y) for y in yaws) <= 10.0 and np.ptp(yaws) > 2.0
    for spec in specs:
        book = spec.objects[0]
        q = book.pose.orientation
        # stands upright; a neighbour on each side leaves no room for a finger (the fingers are > 1 cm thick)
        assert abs(quat_to_matrix(q)[2, 0]) == pytest.approx(1.0)  # its height axis (body x) vertical
        side = rotate(q, (0.0, 1.0, 0.0))
        gaps = []
        for f in spec.fixtures:
            if f.name.startswith("book_") and f.name.endswith("1"):
                d = abs(float(np.dot(np.asarray(f.pose.position) - np.asarray(book.pose.position), side)))
                gaps.append(d - book.size[1] / 2 - f.size[1] / 2)
        assert len(gaps) == 2 and max(gaps) < 0.005
        assert book.size[1] < MAX_APERTURE_M < min(book.size[0], book.size[2])
        # the target rests on the spine face (the face the rotation puts down)
        target = spec.target.pose
        assert quat_to_matrix(target.orientation)[2, 2] == pytest.approx(1.0, abs=1e-9)  # depth axis up
        assert target.position[2] == pytest.approx(book.size[2] / 2)
        assert heading_of(target.orientation) == pytest.approx(yaw_of(target.orientation))


@pytest.mark.parametrize("seed", range(10))
def test_direct_grasp_of_the_shelved_book_finds_no_grasp(seed: int) -> None:
    fb, before, after = _grasp(get("book").make_scene(seed), seed)
    assert not fb.success and fb.error is not None
    assert fb.error.code is ErrorCode.no_grasp_found, fb.error.message
    assert "book_left1" in fb.error.message or "book_right1" in fb.error.message, "the neighbours are what block"
    assert math.dist(before.position, after.position) < 0.005


def test_the_same_book_without_neighbours_is_graspable() -> None:
    """Control: it is the neighbours, not the book, that make the direct grasp impossible."""
    spec = get("book").make_scene(0)
    spec = spec.model_copy(update={"fixtures": [f for f in spec.fixtures if f.name == "shelf_board"]})
    fb, _, _ = _grasp(spec, 0)
    assert fb.success, fb.error


def test_oracle_plan_is_rotate_grasp_moveto_release() -> None:
    manager = EpisodeManager(max_episodes=1)
    try:
        plan = book_task.oracle_plan(description_of("book", 0, manager))
    finally:
        manager.close()
    assert [s.label() for s in plan.steps] == [
        "rotate(book, place=target)",
        "grasp(book)",
        "moveto(book, place=target)",
        "release()",
    ]


@pytest.mark.slow
def test_oracle_solves_book_on_seeds_0_to_9() -> None:
    manager = EpisodeManager(max_episodes=2)
    cache = WorldCache()
    trials = []
    try:
        for seed in range(10):
            plan = book_task.oracle_plan(description_of("book", seed, manager))
            trials.append(run_oracle("book", seed, plan, manager, cache))
    finally:
        manager.close()
        cache.clear()
    report = "\n".join(t.brief() for t in trials)
    print(report)
    assert sum(t.success for t in trials) >= 9, report
    assert max(t.wall_s for t in trials) < 40.0, report
