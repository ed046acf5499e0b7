"""The paper's 'w/o pose' ablation (``subgoals="keypoint"``): a grounded keypoint and a fixed orientation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gateway_fakes import scene_dict
from grounding_fakes import TOLERANCE_M, GroundingPlanner, edge_scene, harness, plan, sample_jobs

from adaptpnp.contracts import ErrorCode, JobKind, SceneSpec, Status


def test_keypoint_subgoals_ground_the_target_and_skip_the_twin(harness_factory) -> None:  # type: ignore[no-untyped-def]
    spec = edge_scene()
    h = harness(harness_factory, spec, GroundingPlanner([plan("target")]))
    task_id = h.run(spec, max_replans=0, subgoals="keypoint")
    scene = SceneSpec.model_validate(spec)
    # no sampling in the twin, no selection: plan -> sample (keypoint) -> execute (-> reflect on the miss)
    assert h.twin.requests == [] and h.planner.select_requests == []
    kinds = [j.kind for j in h.store.list_jobs(task_id)]
    assert kinds == [JobKind.plan, JobKind.sample, JobKind.execute, JobKind.reflect]
    # the target itself was grounded to a pixel and back-projected (on the table top under the target centre)
    (ground,) = h.planner.ground_requests
    assert ground.step.params["place"] == "target"
    (job,) = sample_jobs(h, task_id)
    tx, ty, _ = scene.target.pose.position
    assert np.linalg.norm(np.asarray(job.summary["keypoint"]) - np.array([tx, ty, 0.0])) < TOLERANCE_M
    # the sub-goal keeps the box's orientation (heading 0, not the target's 30 deg) at its resting height
    (step,) = h.executor.step_calls
    assert step.subgoal.orientation == scene.objects[0].pose.orientation
    assert abs(step.subgoal.position[2] - 0.03) < TOLERANCE_M
    task = h.store.require_task(task_id)
    assert task.options.subgoals == "keypoint"
    assert task.status is Status.failed and task.error.code is ErrorCode.target_not_met  # 30 deg off


def test_keypoint_rotate_is_a_fixed_tip_toward_the_keypoint() -> None:
    from adaptpnp.contracts import Pose, Primitive
    from adaptpnp.geometry import quat_to_matrix
    from services.gateway.jobs.keypoint import keypoint_subgoal

    scene = SceneSpec.model_validate(scene_dict())
    box = scene.objects[0]  # 0.2 x 0.12 x 0.06 m lying flat
    current = Pose(position=(0.5, 0.0, 0.03), orientation=(0.0, 0.0, 0.0, 1.0))
    pose = keypoint_subgoal(box, current, (0.5, 0.3, 0.0), Primitive.rotate)  # keypoint along +y
    m = quat_to_matrix(pose.orientation)
    # tipped 90 degrees toward +y: the body z axis (up before) now points along +y, body y points down
    assert np.allclose(m[:, 2], [0.0, 1.0, 0.0], atol=1e-9) and np.allclose(m[:, 1], [0.0, 0.0, -1.0], atol=1e-9)
    assert pose.position == pytest.approx((0.5, 0.3, 0.06))  # resting on its 0.2 x 0.06 face: centre 6 cm up
    # a keypoint 30 degrees off +y: still over the +y support edge (a 90-degree tip lands on a face)
    slanted = keypoint_subgoal(box, current, (0.5 + 0.3 * math.sin(0.52), 0.3 * math.cos(0.52), 0.0), Primitive.rotate)
    assert np.allclose(quat_to_matrix(slanted.orientation), m, atol=1e-9)
    push = keypoint_subgoal(box, current, (0.6, 0.1, 0.0), Primitive.push)
    assert push.orientation == current.orientation and push.position == pytest.approx((0.6, 0.1, 0.03))
    # an unreachable option value is refused at the API
    with pytest.raises(ValueError):
        from adaptpnp.contracts import TaskOptions

        TaskOptions(subgoals="pose6d")  # type: ignore[arg-type]
    assert math.isclose(np.linalg.det(m), 1.0)
