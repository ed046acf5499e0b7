"""Standing a box up over a low stop through the twin and the executor: the twin's sampled rotate sub-goal
(the target at the pivot's landing, the best candidate on the target's face) is what the rotate skill
reaches."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "executor"))
from adaptpnp.contracts import PlanStep, Pose
from adaptpnp.contracts.execution import StepRequest
from adaptpnp.contracts.plan import Primitive
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import quat_from_axis_angle, quat_multiply
from adaptpnp.pivot import find_stop, stood_up_center
from services.executor.skills import run_step
from services.executor.skills.tipping import face_error
from services.twin.pipeline import sample
from tests.executor.executor_scenes import stop_scene, world_and_arm


@pytest.mark.parametrize(("kind", "seed"), [("lying", 0), ("lying", 1), ("book", 2)])
def test_the_twins_stand_up_sub_goal_is_reached_by_the_rotate_skill(kind: str, seed: int) -> None:
    spec, u = stop_scene(seed, kind)
    box = spec.objects[0]
    stop = find_stop(spec, box, box.pose, u, max_height=box.size[2] / 3)
    assert stop is not None
    x, y = stood_up_center(box, box.pose, u, stop)
    q = quat_multiply(quat_from_axis_angle((-u[1], u[0], 0.0), math.pi / 2), box.pose.orientation)
    target = Pose(position=(x, y, 0.1), orientation=q)
    spec = spec.model_copy(update={"target": spec.target.model_copy(update={"pose": target})})
    step = PlanStep(primitive=Primitive.rotate, object="box", params={"place": "target"})
    result = sample(
        SampleRequest(
            scene=spec, step=step, anchor=target.position, n_candidates=32, chunk_size=16, render=False, seed=seed
        )
    )
    on_face = [c for c in result.candidates if math.degrees(face_error(box, c.pose.orientation, q)) < 10.0]
    assert on_face, "the twin offers the stood-up face"
    sub = on_face[0].pose
    assert math.dist(sub.position[:2], (x, y)) < 0.03, "where the pivot lands it"
    world, arm = world_and_arm(spec, seed)
    try:
        done = run_step(world, arm, StepRequest(step_id="r", step=step, subgoal=sub), seed=seed)
        pose = world.get_pose("box")
    finally:
        arm.close()
        world.close()
    assert done.success, done.message + "\n" + "\n".join(done.log)
    assert math.degrees(face_error(box, pose.orientation, sub.orientation)) < 10.0
    assert float(np.hypot(*(np.asarray(pose.position[:2]) - sub.position[:2]))) < 0.04
