"""Tip onto a pad end to end through the API (embedded stack, offline planner): a seeded box lying too wide to
grasp (:mod:`adaptpnp_cli.pad_scenes`), its target standing it on its long side on a raised pad. The first plan's
grasp finds nothing; the replan tips it up onto the pad (the pad is the step it pivots over), grasps it and carries
it to the target."""

from __future__ import annotations

from pathlib import Path

import pytest

from adaptpnp.contracts import SceneSpec
from adaptpnp.geometry import box_corners
from adaptpnp_cli.pad_scenes import pad_scene

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("seed", [0])
def test_a_box_too_wide_to_grasp_is_stood_up_onto_its_pad_then_placed(seed: int, tmp_path: Path) -> None:
    from adaptpnp_cli.embedded import EmbeddedStack

    body = pad_scene(seed)
    spec = SceneSpec.model_validate(body["scene"]["spec"])
    box, pad = spec.objects[0], spec.fixtures[0]
    assert min(box.size[0], box.size[1]) > 0.08  # wider than the gripper opens both ways as it lies
    with EmbeddedStack(tmp_path, planner_backend="offline") as stack:
        task = stack.run(stack.submit(body))
        plans = [
            [step.split("(")[0] for step in j.summary.get("plan", [])]
            for j in stack.jobs(task.id)
            if j.kind.value == "plan"
        ]
    r = task.result
    assert r is not None and r.success, r.message if r else task.error
    assert r.position_error_m is not None and r.position_error_m <= spec.target.tolerances.position_m
    assert r.orientation_error_deg is not None and r.orientation_error_deg <= spec.target.tolerances.orientation_deg
    assert plans[0] == ["grasp", "moveto", "release"]
    assert plans[-1] == ["rotate", "grasp", "moveto", "release"]
    assert spec.target.pose is not None
    low = box_corners(spec.target.pose.position, spec.target.pose.orientation, box.size)[:, 2].min()
    assert low == pytest.approx(pad.size[2], abs=1e-6)  # the target rests on the pad
