"""EpisodeManager: idempotent creation and steps, per-episode locking, eviction, errors to the sub-goal."""

from __future__ import annotations

import threading

import pytest

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.execution import EpisodeCreate, StepRequest
from adaptpnp.contracts.plan import PlanStep, Primitive
from adaptpnp.geometry import pose_multiply, yaw_of
from services.executor.episodes import EpisodeManager, EpisodeNotFoundError
from services.executor.skills import StepRequestError
from tests.executor.executor_scenes import box_scene, narrow_box_scene


def short_push(spec, step_id: str = "push-1") -> StepRequest:
    """A push of the box 4 cm along x (a quick step)."""
    pose = spec.objects[0].pose
    goal = Pose(position=(pose.position[0] + 0.04, pose.position[1], pose.position[2]), orientation=pose.orientation)
    return StepRequest(step_id=step_id, step=PlanStep(primitive=Primitive.push, object="box"), subgoal=goal)


@pytest.fixture
def manager():
    m = EpisodeManager(max_episodes=2)
    yield m
    m.close()


def test_create_is_idempotent_by_id(manager: EpisodeManager) -> None:
    info, created = manager.create(EpisodeCreate(episode_id="ep", scene=box_scene(0)))
    assert created and info.steps_executed == 0
    driver = manager._episodes["ep"].driver
    again, created_again = manager.create(EpisodeCreate(episode_id="ep", scene=box_scene(1)))
    assert not created_again and again.episode_id == "ep"
    assert manager._episodes["ep"].driver is driver, "an existing episode is not rebuilt"


def test_repeated_step_id_returns_the_stored_feedback_and_moves_nothing(manager: EpisodeManager) -> None:
    spec = box_scene(2)
    manager.create(EpisodeCreate(episode_id="ep", scene=spec))
    request = short_push(spec)
    first = manager.execute("ep", request)
    assert first.success, first.error
    assert first.position_error_m is not None and first.position_error_m <= 0.015
    assert first.orientation_error_deg is not None and first.orientation_error_deg <= 5.0
    assert first.actions >= 1 and first.sim_time_s > 0
    pose_after = manager._episodes["ep"].driver.object_poses()["box"]
    time_after = manager.info("ep").sim_time_s
    second = manager.execute("ep", request)
    assert second == first
    assert manager._episodes["ep"].driver.object_poses()["box"] == pose_after
    assert manager.info("ep").sim_time_s == time_after
    assert manager.info("ep").steps_executed == 1


def test_concurrent_duplicates_run_the_step_once(manager: EpisodeManager) -> None:
    spec = box_scene(3)
    manager.create(EpisodeCreate(episode_id="ep", scene=spec))
    request = short_push(spec, "dup")
    results = []
    threads = [threading.Thread(target=lambda: results.append(manager.execute("ep", request))) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 2 and results[0] == results[1]
    assert manager.info("ep").steps_executed == 1


def test_failed_steps_are_recorded_with_their_code(manager: EpisodeManager) -> None:
    spec = box_scene(0)
    manager.create(EpisodeCreate(episode_id="ep", scene=spec))
    fb = manager.execute("ep", StepRequest(step_id="g", step=PlanStep(primitive=Primitive.grasp, object="box")))
    assert not fb.success and fb.error is not None and fb.error.code is ErrorCode.no_grasp_found
    assert "box" in fb.object_poses
    assert fb.position_error_m is None, "a grasp has no sub-goal to measure against"


def test_bad_steps_are_rejected_before_anything_moves(manager: EpisodeManager) -> None:
    spec = box_scene(0)
    manager.create(EpisodeCreate(episode_id="ep", scene=spec))
    with pytest.raises(StepRequestError, match="unknown object 'ghost'"):
        manager.execute(
            "ep",
            StepRequest(step_id="a", step=PlanStep(primitive=Primitive.push, object="ghost"), subgoal=spec.target.pose),
        )
    with pytest.raises(StepRequestError, match="sub-goal"):
        manager.execute("ep", StepRequest(step_id="b", step=PlanStep(primitive=Primitive.push, object="box")))
    assert manager.info("ep").steps_executed == 0


def test_the_least_recently_used_episode_is_evicted(manager: EpisodeManager) -> None:
    manager.create(EpisodeCreate(episode_id="a", scene=box_scene(0)))
    manager.create(EpisodeCreate(episode_id="b", scene=box_scene(1)))
    manager.info("a")  # touch a: b is now the least recently used
    manager.create(EpisodeCreate(episode_id="c", scene=box_scene(2)))
    assert sorted(manager.ids()) == ["a", "c"]
    with pytest.raises(EpisodeNotFoundError):
        manager.info("b")


def test_delete_frees_the_episode(manager: EpisodeManager) -> None:
    manager.create(EpisodeCreate(episode_id="a", scene=box_scene(0)))
    manager.delete("a")
    with pytest.raises(EpisodeNotFoundError):
        manager.observation("a")
    with pytest.raises(EpisodeNotFoundError):
        manager.delete("a")


def test_observation_after_a_step_shows_the_new_pose(manager: EpisodeManager) -> None:
    spec = box_scene(4)
    manager.create(EpisodeCreate(episode_id="ep", scene=spec))
    fb = manager.execute("ep", short_push(spec))
    obs = manager.observation("ep", depth=False)
    assert obs.depth is None
    assert obs.object_poses["box"] == fb.object_poses["box"]
    moved = obs.object_poses["box"].position[0] - spec.objects[0].pose.position[0]
    assert moved == pytest.approx(0.04, abs=0.015)
    assert abs(yaw_of(obs.object_poses["box"].orientation) - yaw_of(spec.objects[0].pose.orientation)) < 0.1


def test_observation_reports_what_the_hand_holds_and_its_grasp_transform(manager: EpisodeManager) -> None:
    """After a grasp the observation names the held object and its pose in the hand's frame (hand pose x in_hand =
    the object's world pose); after the release, nothing."""
    spec = narrow_box_scene(0)
    manager.create(EpisodeCreate(episode_id="ep", scene=spec))
    assert manager.observation("ep", depth=False).held is None
    fb = manager.execute("ep", StepRequest(step_id="g", step=PlanStep(primitive=Primitive.grasp, object="box")))
    assert fb.success, fb.error
    obs = manager.observation("ep", depth=False)
    assert obs.held is not None and obs.held.object == "box"
    arm = manager._episodes["ep"].driver.arm
    hand = arm.tcp_pose()
    pos, _ = pose_multiply(hand, obs.held.in_hand.as_tuple())
    assert pos == pytest.approx(obs.object_poses["box"].position, abs=0.01)
    fb = manager.execute("ep", StepRequest(step_id="r", step=PlanStep(primitive=Primitive.release)))
    assert fb.success, fb.error
    assert manager.observation("ep", depth=False).held is None


def test_two_episodes_step_in_parallel_threads() -> None:
    """Each episode owns its pybullet client; steps of different episodes may run at the same time."""
    manager = EpisodeManager(max_episodes=2)
    try:
        specs = {"a": box_scene(3), "b": box_scene(4)}  # two lying boxes (seeds 5-9 stand)
        for name, spec in specs.items():
            manager.create(EpisodeCreate(episode_id=name, scene=spec))
        results: dict[str, object] = {}

        def run(name: str) -> None:
            results[name] = manager.execute(name, short_push(specs[name], f"{name}-1"))

        threads = [threading.Thread(target=run, args=(n,)) for n in specs]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        for name in specs:
            fb = results[name]
            assert fb.success, fb.error  # type: ignore[attr-defined]
            assert fb.position_error_m <= 0.015  # type: ignore[attr-defined]
    finally:
        manager.close()


def test_a_crashing_skill_is_recorded_as_an_internal_error(manager: EpisodeManager, monkeypatch) -> None:
    import services.executor.driver as driver

    def boom(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise RuntimeError("skill bug")

    monkeypatch.setattr(driver, "run_step", boom)
    manager.create(EpisodeCreate(episode_id="ep", scene=box_scene(0)))
    fb = manager.execute("ep", short_push(box_scene(0)))
    assert not fb.success and fb.error is not None
    assert fb.error.code is ErrorCode.internal_error
    assert "RuntimeError: skill bug" in fb.error.message
    assert fb.log == []
    assert manager.execute("ep", short_push(box_scene(0))) == fb, "the crash is stored like any feedback"


def test_with_a_lease_a_live_episode_is_never_evicted_and_a_full_executor_says_when_to_retry() -> None:
    """Leases: beyond max_episodes a create fails with CapacityError (HTTP 429) instead of evicting a live task's
    episode; once an idle episode's lease lapsed it is evicted (or swept) to make room."""
    from services.executor.episodes import CapacityError

    now = [0.0]
    manager = EpisodeManager(max_episodes=1, lease_s=60, clock=lambda: now[0])
    try:
        manager.create(EpisodeCreate(episode_id="a", scene=box_scene(0)))
        now[0] = 30.0
        with pytest.raises(CapacityError) as info:
            manager.create(EpisodeCreate(episode_id="b", scene=box_scene(1)))
        assert 1.0 <= info.value.retry_after_s <= 30.0 and "EXECUTOR_MAX_EPISODES" in str(info.value)
        assert manager.ids() == ["a"]
        assert manager.sweep() == []
        now[0] = 61.0  # a's task went away: its lease lapsed
        manager.create(EpisodeCreate(episode_id="b", scene=box_scene(1)))
        assert manager.ids() == ["b"]
        now[0] = 200.0
        assert manager.sweep() == ["b"] and len(manager) == 0
    finally:
        manager.close()
