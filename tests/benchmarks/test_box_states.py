"""The Box task's two initial states: seed mapping, ungraspable in both, and the oracle plan solving both."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptpnp.benchmarks import box as box_task
from adaptpnp.benchmarks import get
from adaptpnp.contracts.common import ErrorCode
from adaptpnp.contracts.execution import EpisodeCreate, StepRequest
from adaptpnp.contracts.plan import PlanStep, Primitive
from adaptpnp.geometry import box_corners, quat_to_matrix
from services.executor.arm import MAX_APERTURE_M
from services.executor.episodes import EpisodeManager
from services.twin.world_cache import WorldCache
from tests.benchmarks.oracle_driver import description_of, run_oracle


def _horizontal_extents(spec, pose) -> list[float]:  # type: ignore[no-untyped-def]
    m = quat_to_matrix(pose.orientation)
    return [spec.size[a] for a in range(3) if abs(m[2, a]) < 0.5]


def _upright_axis(pose) -> int:  # type: ignore[no-untyped-def]
    return int(np.argmax(np.abs(quat_to_matrix(pose.orientation)[2, :])))


@pytest.mark.parametrize("seed", range(20))
def test_seed_decides_the_state_and_no_state_fits_the_gripper(seed: int) -> None:
    spec = get("box").make_scene(seed)
    box = spec.objects[0]
    standing = seed % 10 >= 5
    assert box_task.is_standing(seed) is standing
    # standing on end: the 18 cm axis up; lying: the 9 cm axis up; the target always lies
    assert _upright_axis(box.pose) == (0 if standing else 2)
    assert _upright_axis(spec.target.pose) == 2
    for pose in (box.pose, spec.target.pose):
        extents = _horizontal_extents(box, pose)
        assert len(extents) == 2 and min(extents) > MAX_APERTURE_M, f"seed {seed}: {extents} fits the gripper"
        low = float(box_corners(pose.position, pose.orientation, box.size)[:, 2].min())
        assert low == pytest.approx(spec.table.height, abs=1e-9)
    assert get("box").make_scene(seed) == spec, "same seed, same scene"


def test_a_run_of_ten_has_five_of_each_state_and_seeds_0_to_4_lie() -> None:
    states = [box_task.is_standing(s) for s in range(10)]
    assert states == [False] * 5 + [True] * 5
    assert sum(box_task.is_standing(s) for s in range(30, 40)) == 5


def test_oracle_plan_rotates_only_a_standing_box() -> None:
    manager = EpisodeManager(max_episodes=2)
    try:
        lying = box_task.oracle_plan(description_of("box", 0, manager))
        standing = box_task.oracle_plan(description_of("box", 5, manager))
    finally:
        manager.close()
    assert [s.label() for s in lying.steps] == ["push(box, place=target)"]
    assert [s.label() for s in standing.steps] == ["rotate(box, place=target)", "push(box, place=target)"]


@pytest.mark.parametrize("seed", range(10))
def test_direct_grasp_finds_no_grasp_in_either_state(seed: int) -> None:
    """The paper's first plan, a direct grasp-and-move, fails at the grasp with no_grasp_found."""
    spec = get("box").make_scene(seed)
    manager = EpisodeManager(max_episodes=1)
    try:
        manager.create(EpisodeCreate(episode_id="direct", scene=spec, seed=seed))
        before = manager.observation("direct", depth=False).object_poses["box"]
        fb = manager.execute(
            "direct", StepRequest(step_id="g", step=PlanStep(primitive=Primitive.grasp, object="box"), subgoal=before)
        )
        after = manager.observation("direct", depth=False).object_poses["box"]
    finally:
        manager.close()
    assert not fb.success and fb.error is not None
    assert fb.error.code is ErrorCode.no_grasp_found, fb.error.message
    assert math.dist(before.position, after.position) < 0.01, "a failed grasp must not shove the box"


@pytest.mark.slow
def test_oracle_solves_both_states_on_seeds_0_to_9() -> None:
    """rotate + push (standing) or push (lying), sub-goals from the twin, driven through the executor."""
    manager = EpisodeManager(max_episodes=2)
    cache = WorldCache()
    trials = []
    try:
        for seed in range(10):
            plan = box_task.oracle_plan(description_of("box", seed, manager))
            trials.append(run_oracle("box", seed, plan, manager, cache))
    finally:
        manager.close()
        cache.clear()
    report = "\n".join(t.brief() for t in trials)
    print(report)
    assert sum(t.success for t in trials) >= 9, report
    assert sum(t.success for t in trials[5:]) >= 4, "standing seeds:\n" + report
    assert max(t.wall_s for t in trials) < 40.0, report
