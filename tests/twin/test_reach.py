"""IK reachability in the twin's ranking (services/twin/reach.py, ranking.check_reach)."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from adaptpnp.benchmarks import get
from adaptpnp.contracts import PlanStep, Pose, SampleRequest
from adaptpnp.geometry import box_corners, quat_from_yaw
from adaptpnp.panda import MotionError, top_down_orientation
from adaptpnp.sim.world import World
from services.executor.arm import Arm
from services.twin import ranking, reach
from services.twin.pipeline import sample
from services.twin.ranking import WEIGHTS, rank
from services.twin.types import SettleOutcome
from services.twin.world_cache import WorldCache


def _block_request(**overrides: object) -> SampleRequest:
    """A hand push of the Tool Hook block (it lies about 0.97 m out, beyond the arm's reach) around itself."""
    spec = get("tool_hook").make_scene(3)
    block = spec.object("block")
    fields: dict = {
        "scene": spec,
        "step": PlanStep(primitive="push", object="block", params={"place": "target"}),
        "anchor": block.pose.position,
        "position_radius_m": 0.02,
        "n_candidates": 8,
        "chunk_size": 8,
        "render": False,
        "seed": 5,
    }
    fields.update(overrides)
    return SampleRequest(**fields)


def _outcome(sample_id: int, xy: tuple[float, float], yaw: float = 0.0) -> SettleOutcome:
    return SettleOutcome(sample_id=sample_id, pose=Pose(position=(xy[0], xy[1], 0.025), orientation=quat_from_yaw(yaw)))


def test_twin_ik_agrees_with_the_executor_arm() -> None:
    """The twin's kinematics-only Panda and the executor's arm (the same URDF and IK) agree on clear cases."""
    spec = get("box").make_scene(0)
    kin = reach.kinematics(spec)
    world = World(spec)
    arm = Arm(world, seed=0)
    try:
        for x, y, expect in ((0.45, 0.0, True), (0.6, -0.2, True), (0.3, 0.3, True), (0.95, 0.1, False)):
            pos = (x, y, spec.table.height + 0.04)
            orn = top_down_orientation(0.3)
            twin = reach.solve(kin, pos, orn, reach.reach_rng(0, 0)) is not None
            try:
                arm.solve_ik(pos, orn)
                executor = True
            except MotionError:
                executor = False
            assert twin == executor == expect, (x, y)
            if twin:
                q = reach.solve(kin, pos, orn, reach.reach_rng(0, 0))
                assert q is not None
                fpos, _ = kin.fk(q)
                assert np.linalg.norm(fpos - np.asarray(pos)) < reach.TOL_M
                assert np.all(q >= kin.lower - 1e-4) and np.all(q <= kin.upper + 1e-4)
    finally:
        arm.close()
        world.close()


def test_the_kinematics_never_enter_the_physics_world() -> None:
    """The twin's Panda lives in its own client: the sampling world holds no arm (only the scene's bodies)."""
    cache = WorldCache()
    req = _block_request()
    sample(req, cache=cache)
    world = cache.get(req.scene)
    kin = reach.kinematics(req.scene)
    assert kin.client != world.client
    n_bodies = p.getNumBodies(physicsClientId=world.client)
    assert n_bodies == 1 + len(req.scene.fixtures) + len(req.scene.objects)  # table, fixtures, objects
    cache.clear()


def test_an_unreachable_candidate_ranks_below_a_reachable_one() -> None:
    """From 0.70 m out, a push to 0.95 m (its contact pose at the end lies beyond the arm) ranks below one to a
    reachable spot, although its cheap scores (at the anchor) are higher."""
    req = _block_request(anchor=(0.95, 0.0, 0.025), object_poses={"block": Pose(position=(0.70, 0.0, 0.025))})
    far, near = _outcome(0, (0.95, 0.0)), _outcome(1, (0.55, 0.30))
    ranked = rank(req, [far, near])
    by_id = {r.sample_id: r for r in ranked}
    assert by_id[0].score > by_id[1].score  # the geometric terms alone prefer the far one ...
    assert by_id[0].scores["ik"] == 0.0 and by_id[1].scores["ik"] == 1.0
    assert [r.sample_id for r in ranked] == [1, 0]  # ... the IK check puts it last
    assert set(by_id[1].scores) == {*WEIGHTS, "ik"}


def test_without_reachable_candidates_the_step_still_gets_its_subgoals() -> None:
    """Every hand-push candidate of a block beyond reach is unreachable: ranked, returned, marked ``ik`` 0 (the
    executor's out_of_reach then tells the planner to take a tool)."""
    result = sample(_block_request())
    assert result.candidates
    assert all(c.scores["ik"] == 0.0 for c in result.candidates)


def test_ik_checks_only_the_best_few(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []
    real = reach.reachable

    def counting(*args: object, **kwargs: object) -> str | None:
        calls.append(1)
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(ranking, "reachable", counting)
    req = _block_request(n_candidates=32, chunk_size=32)
    sample(req)
    assert len(calls) == ranking.IK_CHECKS  # all unreachable: the cap
    calls.clear()
    spec = get("box").make_scene(0)
    box = spec.objects[0]
    near = req.model_copy(
        update={
            "scene": spec,
            "step": PlanStep(primitive="push", object=box.name, params={"place": "target"}),
            "anchor": box.pose.position,
        }
    )
    sample(near)
    assert near.top_k <= len(calls) < ranking.IK_CHECKS  # stops once top_k distinct reachable ones are found


def test_reachability_ranking_is_deterministic() -> None:
    req = _block_request(anchor=(0.8, 0.1, 0.025), position_radius_m=0.1, n_candidates=48, chunk_size=16)
    first = sample(req)
    reach._KINEMATICS.clear()  # a fresh kinematics client, as in another process
    second = sample(req.model_copy(update={"chunk_size": 5}))
    assert [(c.sample_id, c.scores) for c in first.candidates] == [(c.sample_id, c.scores) for c in second.candidates]


def test_moveto_and_rotate_hand_poses_are_checked() -> None:
    spec = get("box").make_scene(0)
    box = spec.objects[0]
    for primitive in ("moveto", "rotate"):
        req = SampleRequest(
            scene=spec,
            step=PlanStep(primitive=primitive, object=box.name),
            anchor=(0.5, 0.0, spec.table.height),
            n_candidates=8,
            chunk_size=8,
            render=False,
            seed=1,
        )
        result = sample(req)
        assert result.candidates and all(c.scores.get("ik") == 1.0 for c in result.candidates), primitive
        poses = reach.hand_poses(req, box, box.pose, result.candidates[0].pose)
        assert poses and all(len(hp.orientations) >= 1 for hp in poses)
    far = reach.hold_pose(box, Pose(position=(1.1, 0.0, 0.05)), "place")
    assert reach.reachable(reach.kinematics(spec), [far], reach.reach_rng(0, 0)) == "place"


def _grasp_transform(obj_pose: Pose, hand_pos: tuple[float, float, float], hand_yaw: float) -> Pose:
    """The object's pose in the frame of a top-down hand at ``hand_pos`` (what the executor's grasp records)."""
    from adaptpnp.geometry import pose_invert, pose_multiply

    pos, orn = pose_multiply(pose_invert((hand_pos, top_down_orientation(hand_yaw))), obj_pose.as_tuple())
    return Pose(position=pos, orientation=orn)


def test_moveto_reach_uses_the_grasp_transform_of_the_held_object() -> None:
    """With the executor's grasp transform the twin checks the hand pose that really places the object: every
    symmetric placement is an option, a transform holding the object far out of the hand makes a reachable
    candidate unreachable, and the sampled candidates' ik scores follow."""
    spec = get("box").make_scene(0)
    box = spec.objects[0]
    top = float(box_corners(box.pose.position, box.pose.orientation, box.size)[:, 2].max())
    close = _grasp_transform(box.pose, (box.pose.position[0], box.pose.position[1], top - 0.015), 0.3)
    # the same object held 1 m beyond the fingertips (a lever no real grasp gives): the hand would be 1 m above
    # (or, placed upside down, below) the candidate, out of reach either way
    far_hand = (box.pose.position[0], box.pose.position[1], top + 1.0)
    far = _grasp_transform(box.pose, far_hand, 0.0)
    candidate = Pose(position=(0.62, 0.0, box.pose.position[2]), orientation=box.pose.orientation)
    poses = reach.held_poses(box, candidate, close, spec.table.height)
    assert [hp.label for hp in poses] == ["place (held)", "pre-place (held)"]
    assert all(len(hp.options()) == len(box.symmetries()) for hp in poses)
    # the place pose is the hand above the candidate, as the grasp held it (raised by the placing clearance)
    assert poses[0].position[:2] == pytest.approx(candidate.position[:2], abs=1e-9)
    assert poses[1].position[2] - poses[0].position[2] == pytest.approx(reach.PREPLACE_M)
    kin = reach.kinematics(spec)
    assert reach.reachable(kin, poses, reach.reach_rng(0, 0)) is None
    assert reach.reachable(kin, reach.held_poses(box, candidate, far, spec.table.height), reach.reach_rng(0, 0))

    def request(in_hand: Pose | None) -> SampleRequest:
        return SampleRequest(
            scene=spec,
            step=PlanStep(primitive="moveto", object=box.name, params={"place": "target"}),
            anchor=candidate.position,
            held_in_hand=in_hand,
            n_candidates=8,
            chunk_size=8,
            render=False,
            seed=3,
        )

    near_result, far_result = sample(request(close)), sample(request(far))
    assert near_result.candidates and all(c.scores.get("ik") == 1.0 for c in near_result.candidates)
    assert far_result.candidates and all(c.scores.get("ik") == 0.0 for c in far_result.candidates)
