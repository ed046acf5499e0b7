"""The MPPI baseline: its geometry and update rule, and a tiny real episode on Box through the twin and executor."""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.benchmarks import get
from adaptpnp.contracts.rollouts import APPROACH_GAP_M, RolloutRequest
from adaptpnp.geometry import box_corners
from adaptpnp_cli.baselines.mppi import MPPIController, MPPISettings, run_episode, state_cost, to_poke
from services.common.clients import ExecutorClient, TwinClient
from services.common.transport import InProcessTransport
from services.executor.app import create_app as executor_app
from services.executor.settings import ExecutorSettings
from services.twin.app import create_app as twin_app
from services.twin.settings import TwinSettings


def test_a_poke_starts_behind_the_footprint_and_ends_past_first_contact() -> None:
    scene = get("box").make_scene(2001)
    poses = {o.name: o.pose for o in scene.objects}
    box = scene.objects[0]
    for heading in np.linspace(-math.pi, math.pi, 7):
        poke = to_poke(scene, poses, np.array([heading, 0.0, 0.03, 0.5]))
        rel = box_corners(box.pose.position, box.pose.orientation, box.size)[:, :2] - np.asarray(poke.start)
        u = np.array([math.cos(heading), math.sin(heading)])
        assert (rel @ u).min() >= APPROACH_GAP_M  # every corner ahead of the fingertips' start by the gap
        assert poke.length == APPROACH_GAP_M + 0.03
        assert scene.table.height < poke.tip_z < box.pose.position[2] + box.size[2] / 2


def test_the_update_moves_the_nominal_sequence_to_the_cheap_samples() -> None:
    scene = get("box").make_scene(2001)
    ctl = MPPIController(scene, MPPISettings(samples=8, horizon=2, temperature=0.1), seed=3)
    params = ctl.sample()
    assert params.shape == (8, 2, 4) and np.allclose(params[0], ctl.mean)  # the nominal sequence is sample 0
    costs = np.full(8, 10.0)
    costs[5] = 1.0
    ctl.update(params, costs)
    assert np.allclose(ctl.mean, params[5], atol=1e-6)  # exp(-9 / 0.1): all weight on the cheap one


def test_a_tiny_mppi_episode_on_box_makes_progress() -> None:
    twin = TwinClient("http://twin", transport=InProcessTransport(twin_app(TwinSettings(mode="inline"))).start())
    executor = ExecutorClient("http://executor", transport=InProcessTransport(executor_app(ExecutorSettings())).start())
    scene = get("box").make_scene(2000)
    start_cost = state_cost(scene, {o.name: o.pose for o in scene.objects})
    settings = MPPISettings(samples=8, horizon=1, step_budget=2, time_budget_s=60)
    out = run_episode(twin, executor, scene, episode_id="mppi-tiny", seed=2000, settings=settings)
    assert out["pokes"] >= 1 and out["rollouts"] == 8 * out["pokes"]
    assert out["errors"] == []  # the executor's arm made every poke
    assert out["cost_trace"][-1] < start_cost  # the executed pokes moved the box toward its target
    assert out["stopped"] in ("success", "step_budget")


def test_the_lookahead_rolls_out_what_the_shifted_sequence_will_execute() -> None:
    """A sequence's later pokes are anchored at the object's pose after the earlier ones, in the rollout too.

    After a poke is executed the nominal sequence is shifted and its next poke is placed relative to the object's
    new observed pose; the rollout must have evaluated that same poke (not one anchored at the pose before the
    first poke, which the object has left): two identical pushes move the box about twice as far as one.
    """
    from adaptpnp_cli.baselines.mppi import rollout_sequences
    from services.twin.rollouts import InlineRolloutRunner, RolloutWorldCache, rollout_all

    scene = get("box").make_scene(2000)
    poses = {o.name: o.pose for o in scene.objects}
    push = np.array([0.0, 0.0, 0.04, 0.4])
    params = np.stack([push, push])[None]  # one sequence: the same push twice
    request = RolloutRequest(scene=scene, object_poses=poses, sequences=rollout_sequences(scene, params))
    (twice,) = rollout_all(request, InlineRolloutRunner(RolloutWorldCache(1))).outcomes
    start = np.asarray(poses["box"].position[:2])
    d1 = float(np.linalg.norm(np.asarray(twice.poses[0]["box"].position[:2]) - start))
    d2 = float(np.linalg.norm(np.asarray(twice.poses[1]["box"].position[:2]) - start))
    assert d1 > 0.02 and d2 > 1.6 * d1, (d1, d2)
    # the second poke the twin simulated is the one the executor would run from the pose the first one left
    second = to_poke(scene, twice.poses[0], push)
    assert twice.actions[1] == second
