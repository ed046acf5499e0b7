"""The card tasks' targets lie on a raised pad: pushing the card there along the table cannot succeed.

Without the pad a single push to a flat target on the table solved Edge, Wall, Slope and Slot (measured with the
offline planner, seed 2000 of each), so their fixture step and the grasp were not needed.
"""

from __future__ import annotations

import pytest

from adaptpnp.benchmarks import get
from adaptpnp.benchmarks.common import PAD_HEIGHT_M
from adaptpnp.contracts.execution import EpisodeCreate, StepRequest
from adaptpnp.contracts.plan import PlanStep, Primitive
from adaptpnp.contracts.scene import position_error_m
from services.executor.episodes import EpisodeManager

CARD_TASKS = ["edge", "wall", "slope", "slot"]


@pytest.mark.parametrize("task", CARD_TASKS)
def test_the_target_lies_on_the_pad(task: str) -> None:
    spec = get(task).make_scene(0)
    pad = next(f for f in spec.fixtures if f.name == "pad")
    target = spec.target.pose
    assert target is not None
    card = spec.object("card")
    assert target.position[2] == pytest.approx(PAD_HEIGHT_M + card.size[2] / 2)
    half = pad.size[0] / 2
    assert abs(target.position[0] - pad.pose.position[0]) < half
    assert abs(target.position[1] - pad.pose.position[1]) < half


@pytest.mark.slow
@pytest.mark.parametrize("task", CARD_TASKS)
def test_pushing_the_card_to_its_target_fails(task: str) -> None:
    spec = get(task).make_scene(0)
    manager = EpisodeManager(max_episodes=1)
    manager.create(EpisodeCreate(episode_id="pad", scene=spec, seed=0))
    try:
        fb = manager.execute(
            "pad",
            StepRequest(
                step_id="push",
                step=PlanStep(primitive=Primitive.push, object="card", params={"place": "target"}),
                subgoal=spec.target.pose,
                time_budget_s=60.0,
            ),
        )
        final = manager.observation("pad", depth=False).object_poses["card"]
    finally:
        manager.delete("pad")
    assert not fb.success
    assert spec.target.pose is not None
    assert position_error_m(final.position, spec.target.pose.position) > spec.target.tolerances.position_m
