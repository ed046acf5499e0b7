"""The twin's correctness guarantees: what it reports feasible is at rest, and reproducible.

- Every candidate reported feasible, re-simulated from scratch in a fresh world (a new pybullet client
  built from the same scene, the other objects at their current poses), stays within 2 mm and 1 degree
  of its reported pose for one simulated second; and evaluated again from its placement in a fresh twin
  world it settles to the same pose (within the stated 1e-6 m / 1e-6 rad).
- A seeded job returns the same outcomes run after run and whatever the chunking, also where sleeping
  bystanders are involved; sleeping changes no outcome, even for candidates that strike the bystanders.
- A bad request fails with ``invalid_request`` naming the problem before any chunk is queued. (A pixel
  outside the image never reaches the twin: the gateway refuses it, tests/gateway/test_grounding_loop.py.)
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from test_fixture_subgoals import grounded_request
from twin_factories import box_scene, clutter_scene, push_request

from adaptpnp.contracts import ErrorCode, PlanStep, SampleRequest
from adaptpnp.geometry import quat_angle_acos, quat_from_axis_angle, quat_from_yaw, quat_multiply
from adaptpnp.sim.world import World
from services.twin.generators import generate
from services.twin.pipeline import InlineRunner, evaluate_all, sample
from services.twin.scene import current_poses
from services.twin.settle import TwinWorld
from services.twin.types import Placement, SettleOutcome, TwinError
from services.twin.world_cache import WorldCache

#: Re-simulated for this many steps (one second at 240 Hz).
RESIM_STEPS = 240
MAX_DRIFT_M = 0.002
MAX_TURN_DEG = 1.0


CASES = ("box", "clutter", "clutter-among-blocks", "wall", "book-rotate", "tool-hook")


@functools.cache
def _request(case: str) -> SampleRequest:
    if case == "box":
        return push_request(box_scene(), n_candidates=24, position_radius_m=0.05, yaw_range_rad=1.0, seed=3)
    if case == "clutter":
        return push_request(clutter_scene(), n_candidates=24, position_radius_m=0.06, yaw_range_rad=1.0, seed=4)
    if case == "clutter-among-blocks":  # placed among the blocks: many overlap one, the rest rest beside them
        return push_request(
            clutter_scene(),
            n_candidates=24,
            anchor=(0.36, -0.12, 0.0),
            position_radius_m=0.05,
            yaw_range_rad=3.0,
            seed=5,
        )
    if case == "wall":  # a benchmark task with fixtures: the card pushed against the wall, leaning on it
        return grounded_request("wall", 0, n_candidates=24)
    if case == "book-rotate":  # the Book task's rotate step among the shelf's fixtures
        return _task_request("book", n_candidates=24)
    if case == "tool-hook":  # two movable objects (the bystander sleeps): the block pushed, the hook near
        return _task_request("tool_hook", n_candidates=24, position_radius_m=0.04)
    raise KeyError(case)


def _task_request(task_name: str, **overrides: object) -> SampleRequest:
    """The first step of the task's oracle plan, anchored at the task's target."""
    import importlib

    from adaptpnp.benchmarks import get
    from adaptpnp.sim.render import observe

    spec = get(task_name).make_scene(0)
    with World(spec) as world:
        obs = observe(world)
    plan = importlib.import_module(f"adaptpnp.benchmarks.{task_name}").oracle_plan(obs.description)
    step = plan.steps[0]
    anchor = spec.target.pose.position if spec.target.pose is not None else spec.target.region.center
    fields: dict[str, object] = {
        "scene": spec,
        "object_poses": obs.object_poses,
        "step": PlanStep(primitive=step.primitive, object=step.object, params={"place": "target"}),
        "anchor": anchor,
        "render": False,
        "seed": 1,
    }
    fields.update(overrides)
    return SampleRequest(**fields)


def _resimulate(request: SampleRequest, feasible: list[SettleOutcome]) -> list[str]:
    """Failures of the from-scratch check, one line per candidate that drifted or did not reproduce."""
    assert request.step.object is not None
    name = request.step.object
    current = current_poses(request)
    placements = {pl.sample_id: pl for pl in generate(request, [o.sample_id for o in feasible])}
    failures = []
    for o in feasible:
        assert o.pose is not None
        with World(request.scene) as world:  # a new client per candidate: nothing carried over
            world.set_object_poses({**current, name: o.pose})
            world.step(RESIM_STEPS)
            after = world.get_pose(name)
        moved = math.dist(after.position, o.pose.position)
        turned = math.degrees(quat_angle_acos(after.orientation, o.pose.orientation))
        if moved >= MAX_DRIFT_M or turned >= MAX_TURN_DEG:
            failures.append(f"candidate {o.sample_id} moved {1000 * moved:.2f} mm, turned {turned:.2f} deg")
    fresh = TwinWorld(request.scene)
    try:
        for o in feasible[:6]:
            again = fresh.evaluate(name, placements[o.sample_id], current)
            assert again.pose is not None and o.pose is not None, (o.sample_id, again.reason)
            d = math.dist(again.pose.position, o.pose.position)
            a = quat_angle_acos(again.pose.orientation, o.pose.orientation)
            if d > 1e-6 or a > 1e-6:
                failures.append(f"candidate {o.sample_id} settled {d:.2e} m / {a:.2e} rad elsewhere in a fresh world")
    finally:
        fresh.close()
    return failures


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_feasible_candidates_stay_put_when_resimulated_in_a_fresh_world(case: str) -> None:
    request = _request(case)
    evaluation = evaluate_all(request, InlineRunner(WorldCache(1)))
    feasible = evaluation.feasible
    assert len(feasible) >= 4, f"{case}: only {len(feasible)} feasible ({evaluation.rejected})"
    failures = _resimulate(request, feasible)
    assert not failures, f"{case}: " + "; ".join(failures)


def test_a_seeded_job_is_the_same_run_after_run_and_whatever_the_chunking() -> None:
    request = _request("clutter-among-blocks")
    runs = [
        evaluate_all(request.model_copy(update={"chunk_size": size}), InlineRunner(WorldCache(1)))
        for size in (24, 24, 5, 1)
    ]
    first = runs[0].outcomes
    assert {o.reason for o in first} >= {None, "interpenetrating"}  # both kinds occur: a real test
    for other in runs[1:]:
        assert other.outcomes == first  # bit for bit: poses, reasons, steps, contacts


def _dropped_placements(n: int, seed: int) -> list[Placement]:
    """The clutter box dropped from up to 8 cm, turned and tilted, over and among the blocks."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        x, y = 0.30 + rng.uniform(-0.2, 0.2), -0.30 + rng.uniform(-0.2, 0.2)
        z = 0.045 + rng.uniform(0.0, 0.08)
        q = quat_multiply(quat_from_yaw(rng.uniform(-3, 3)), quat_from_axis_angle((1, 0, 0), rng.uniform(-0.3, 0.3)))
        out.append(Placement(k, (x, y, z), tuple(float(c) for c in q)))
    return out


@pytest.mark.slow
def test_sleeping_bystanders_change_no_outcome_in_any_order() -> None:
    spec = clutter_scene()
    current = {o.name: o.pose for o in spec.objects}
    resting = generate(push_request(spec, n_candidates=16, position_radius_m=0.06, yaw_range_rad=1.0), range(16))
    dropped = [Placement(16 + pl.sample_id, pl.position, pl.orientation) for pl in _dropped_placements(24, seed=0)]
    placements = resting + dropped

    def run(sleeping: bool, order: list[Placement]) -> tuple[dict[int, SettleOutcome], int]:
        world = TwinWorld(spec, sleeping=sleeping)
        woke = 0
        simulate = world._evaluate

        def counting(*args: object, **kwargs: object) -> tuple[SettleOutcome, bool]:
            nonlocal woke
            outcome, moved = simulate(*args, **kwargs)  # type: ignore[arg-type]
            woke += moved
            return outcome, moved

        world._evaluate = counting  # type: ignore[method-assign]
        try:
            assert world.sleeping is sleeping
            return {o.sample_id: o for o in (world.evaluate("box", pl, current) for pl in order)}, woke
        finally:
            world.close()

    reference, _ = run(False, placements)
    reasons = {o.reason for o in reference.values()}
    assert {None, "toppled", "interpenetrating"} <= reasons  # resting, striking, overlapping: all exercised
    asleep, woke = run(True, placements)
    assert asleep == reference
    assert 0 < woke < len(placements) - 6  # both paths taken: bystanders left asleep, and woken (then redone)
    assert run(True, placements[::-1])[0] == reference
    assert run(False, placements[::-1])[0] == reference


def test_a_sleeping_bystander_stays_asleep_until_touched() -> None:
    """What sleeping relies on: a teleported bystander does not move by itself, the candidate does."""
    spec = clutter_scene()
    world = TwinWorld(spec)
    try:
        poses = {o.name: o.pose.as_tuple() for o in spec.objects}
        (x, y, _), orn = poses["block0"]
        poses["block0"] = ((x, y, 0.3), orn)  # in mid-air
        (bx, by, bz), born = poses["box"]
        poses["box"] = ((bx, by, bz + 0.05), born)
        world.place_all(poses, active="box")
        world.world.step(60)
        assert world.world.get_pose("block0").position[2] == 0.3  # asleep: not integrated at all
        assert world.world.get_pose("box").position[2] < bz + 0.01  # awake: it fell onto the table
        world.place_all(poses)  # no candidate: everything awake (as the renders use it)
        world.world.step(60)
        assert world.world.get_pose("block0").position[2] < 0.29
    finally:
        world.close()
    single = TwinWorld(box_scene())
    try:
        assert not single.sleeping  # one movable object: nothing to put to sleep
    finally:
        single.close()


class _RecordingRunner(InlineRunner):
    """An inline runner that records the chunks it was handed (a bad request must not reach the workers)."""

    def __init__(self) -> None:
        super().__init__(WorldCache(1))
        self.calls = 0

    def run(self, request: SampleRequest, chunks: list[list[int]]) -> list:  # type: ignore[override]
        self.calls += 1
        return super().run(request, chunks)


@pytest.mark.parametrize(
    ("overrides", "needle"),
    [
        ({"anchor": (0.5, 0.0, 1.2)}, "no support surface near the point"),
        ({"anchor": (1.6, 0.9, 0.0)}, "is not above the support surface"),
        ({"step": PlanStep(primitive="push", object="sofa")}, "unknown object 'sofa'"),
        ({"step": PlanStep(primitive="moveto", object="block9")}, "the scene's movable objects are box, block0"),
    ],
)
def test_bad_requests_fail_before_any_chunk_is_queued(overrides: dict, needle: str) -> None:
    runner = _RecordingRunner()
    request = push_request(clutter_scene(), n_candidates=8, **overrides)
    with pytest.raises(TwinError) as err:
        sample(request, runner)
    assert err.value.code is ErrorCode.invalid_request and err.value.status == 422
    assert needle in err.value.message
    assert runner.calls == 0  # refused up front, not an empty success after simulating nothing
