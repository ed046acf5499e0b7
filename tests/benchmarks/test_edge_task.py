"""Edge: the card cannot be grasped where it lies; pushed over the edge it is grasped, carried and placed.

Driven through the executor's episode API (create, then one step request per primitive), with the
push sub-goal from :func:`adaptpnp.benchmarks.edge.overhang_subgoal` standing in for the
"nearest table edge" anchor and the scene target as the moveto sub-goal.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from adaptpnp.benchmarks import edge, get, names
from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.execution import EpisodeCreate, ExecutionFeedback, StepRequest
from adaptpnp.contracts.observation import SceneDescription
from adaptpnp.contracts.plan import PlanStep, Primitive
from adaptpnp.contracts.scene import orientation_error_deg, position_error_m
from services.executor.episodes import EpisodeManager


def step(manager: EpisodeManager, eid: str, sid: str, primitive: Primitive, subgoal: Pose | None = None, **kw):
    obj = None if primitive is Primitive.release else "card"
    request = StepRequest(step_id=sid, step=PlanStep(primitive=primitive, object=obj), subgoal=subgoal, **kw)
    return manager.execute(eid, request)


def test_edge_is_registered_reproducible_and_documented() -> None:
    assert "edge" in names()
    a, b = get("edge").make_scene(4), get("edge").make_scene(4)
    assert a == b and a != get("edge").make_scene(5)
    for section in ("Description", "Randomisation", "Success condition", "Deviation"):
        assert section in edge.__doc__
    card = a.object("card")
    edge_y = a.table.center[1] + a.table.size[1] / 2
    assert 0.09 <= edge_y - card.pose.position[1] <= 0.21, "the card starts 10-20 cm from the edge"
    assert a.target.pose is not None and abs(a.target.pose.position[1] - card.pose.position[1]) > 0.2


def test_oracle_plan_is_push_to_the_edge_grasp_moveto_release() -> None:
    desc = SceneDescription(
        text="a card",
        scene_name="edge-3",
        bodies=[],
        table_top_z=0.0,
        table_bounds=(0.0, 1.0, -0.4, 0.4),
        target_object="card",
        gripper_max_aperture_m=0.08,
    )
    plan = edge.oracle_plan(desc)
    assert [s.label() for s in plan.steps] == [
        "push(card, place=nearest table edge)",
        "grasp(card)",
        "moveto(card, place=target)",
        "release()",
    ]


def test_overhang_subgoal_puts_4_5_cm_over_the_nearest_edge() -> None:
    spec = get("edge").make_scene(0)
    goal = edge.overhang_subgoal(spec)
    card = spec.object("card")
    from adaptpnp.geometry import box_corners

    corners = box_corners(goal.position, goal.orientation, card.size)
    edge_y = spec.table.center[1] + spec.table.size[1] / 2
    assert float(corners[:, 1].max()) - edge_y == pytest.approx(edge.OVERHANG_M, abs=1e-6)


@pytest.mark.parametrize("seed", range(10))
def test_a_direct_grasp_and_move_fails_with_no_grasp_found(seed: int) -> None:
    spec = get("edge").make_scene(seed)
    manager = EpisodeManager(max_episodes=1)
    try:
        manager.create(EpisodeCreate(episode_id=f"edge-direct-{seed}", scene=spec, seed=seed))
        fb = step(manager, f"edge-direct-{seed}", "g", Primitive.grasp)
        assert not fb.success and fb.error is not None
        assert fb.error.code is ErrorCode.no_grasp_found
        assert "collide with the table" in fb.error.message and "flush" in fb.error.message
        moved = step(manager, f"edge-direct-{seed}", "m", Primitive.moveto, spec.target.pose)
        assert not moved.success and moved.error is not None and moved.error.code is ErrorCode.not_grasped
        still = fb.object_poses["card"]
        assert position_error_m(still.position, spec.object("card").pose.position) < 0.005, "nothing moved"
    finally:
        manager.close()


def thin_card_scene(seed: int, thickness: float):  # type: ignore[no-untyped-def]
    """The Edge scene of ``seed`` with the card (and its target) ``thickness`` thick, still lying flat."""
    spec = get("edge").make_scene(seed)
    card, target = spec.object("card"), spec.target.pose
    assert target is not None
    dz = (thickness - card.size[2]) / 2
    card = card.model_copy(
        update={
            "size": (card.size[0], card.size[1], thickness),
            "pose": card.pose.model_copy(update={"position": (*card.pose.position[:2], card.pose.position[2] + dz)}),
        }
    )
    goal = target.model_copy(update={"position": (*target.position[:2], target.position[2] + dz)})
    return spec.model_copy(update={"objects": [card], "target": spec.target.model_copy(update={"pose": goal})})


def run_edge(seed: int, thickness: float | None = None) -> tuple[bool, float, float, float, list[ExecutionFeedback]]:
    spec = get("edge").make_scene(seed) if thickness is None else thin_card_scene(seed, thickness)
    target = spec.target.pose
    assert target is not None
    manager = EpisodeManager(max_episodes=1)
    eid = f"edge-{seed}"
    t0 = time.monotonic()
    feedback: list[ExecutionFeedback] = []
    try:
        manager.create(EpisodeCreate(episode_id=eid, scene=spec, seed=seed))
        over = edge.overhang_subgoal(spec)
        plan = [
            (Primitive.push, over, {"position_tolerance_m": 0.01, "orientation_tolerance_deg": 8.0}),
            (Primitive.grasp, None, {}),
            (Primitive.moveto, target, {}),
            (Primitive.release, None, {}),
        ]
        for i, (primitive, subgoal, kw) in enumerate(plan):
            fb = step(manager, eid, f"{eid}-{i}", primitive, subgoal, **kw)
            feedback.append(fb)
            if not fb.success:
                break
        final = feedback[-1].object_poses["card"]
    finally:
        manager.close()
    d = position_error_m(final.position, target.position)
    e = orientation_error_deg(spec.object("card"), final.orientation, target.orientation)
    ok = all(f.success for f in feedback) and len(feedback) == 4 and d <= 0.03 and e <= 10.0
    return ok, d, e, time.monotonic() - t0, feedback


@pytest.mark.slow
def test_push_to_the_edge_then_grasp_moveto_release_succeeds_on_seeds_0_to_9() -> None:
    rows = []
    for seed in range(10):
        ok, d, e, wall, feedback = run_edge(seed)
        steps = ", ".join("ok" if f.success else (f.error.code.value if f.error else "?") for f in feedback)
        rows.append((seed, ok, d, e, wall, steps))
    report = "\n".join(
        f"seed {s}: {'success' if ok else 'FAIL'} [{steps}] {d * 100:.1f} cm {e:.1f} deg {wall:.1f} s"
        for s, ok, d, e, wall, steps in rows
    )
    print(report)
    successes = sum(r[1] for r in rows)
    assert successes >= 9, report
    assert max(r[4] for r in rows) < 40.0, "one episode must stay well under 40 s of wall time"
    assert all(math.isfinite(r[2]) for r in rows)
    assert np.median([r[2] for r in rows]) < 0.02


@pytest.mark.parametrize("seed", range(3))
def test_a_thin_card_of_a_generated_thickness_is_slid_over_the_edge_and_placed(seed: int) -> None:
    """Cards 0.9-1.1 cm thick (the paper's 1 cm; the benchmark's is 1.5 cm), the thickness drawn from the seed:
    the push keeps the fingertips at the card's mid-height (they used to stay 8 mm up and slide over it)."""
    thickness = float(np.random.default_rng([seed, 0x7C1D]).uniform(0.009, 0.011))
    ok, d, e, _wall, feedback = run_edge(100 + seed, thickness)
    steps = ", ".join("ok" if f.success else (f.error.message if f.error else "?") for f in feedback)
    assert ok, f"{thickness * 100:.2f} cm card, seed {100 + seed}: [{steps}] {d * 100:.1f} cm {e:.1f} deg"
