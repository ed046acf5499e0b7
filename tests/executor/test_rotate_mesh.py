"""Rotate for meshes: the tipping move onto another resting pose comes from the mesh's contact hull (the direction
the sub-goal's down side faces now, the hull's support farthest that way as the pivot), and a push tips a mesh
where the pivot holds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptpnp.assets import contact_vertices, resting_height, resting_poses
from adaptpnp.contracts import SceneSpec
from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.execution import StepRequest
from adaptpnp.contracts.plan import PlanStep, Primitive
from adaptpnp.contracts.scene import MeshSpec
from adaptpnp.geometry import heading_of, quat_to_matrix, up_in_body, with_heading
from adaptpnp_cli.mesh_scenes import mesh_scene
from services.executor.skills import run_step
from services.executor.skills.tipping import face_error, mesh_tip_plans
from tests.executor.executor_scenes import world_and_arm


def _scene(asset: str, rest: int, seed: int = 0) -> SceneSpec:
    return SceneSpec.model_validate(mesh_scene(asset, seed, rest=rest)["scene"]["spec"])


def _subgoal(spec: SceneSpec, pose: Pose, rest: int) -> Pose:
    obj = spec.objects[0]
    assert obj.mesh is not None
    r = resting_poses(obj.mesh)[rest]
    return Pose(
        position=(*pose.position[:2], r.height), orientation=with_heading(r.orientation, heading_of(pose.orientation))
    )


@pytest.mark.parametrize("asset", ["duck", "bunny", "teddy"])
def test_the_tip_lands_on_the_sub_goals_resting_pose_about_the_hulls_support(asset: str) -> None:
    poses = resting_poses(MeshSpec.model_validate({"asset": asset}))
    checked = 0
    for i in range(3):
        spec = _scene(asset, i, seed=i)
        obj = spec.objects[0]
        assert obj.mesh is not None
        points = contact_vertices(obj.mesh) @ quat_to_matrix(obj.pose.orientation).T + np.asarray(obj.pose.position)
        for j in range(len(poses)):
            if j == i:
                continue
            goal = _subgoal(spec, obj.pose, j)
            (plan,) = mesh_tip_plans(obj, obj.pose, goal)
            assert face_error(obj, plan.predicted, goal.orientation) < 1e-6
            down_now = quat_to_matrix(obj.pose.orientation) @ -up_in_body(goal.orientation)
            assert plan.angle == pytest.approx(math.acos(-down_now[2]), abs=1e-9)
            # the pivot is on the table, the farthest of the hull's support toward the tip; the push behind it all
            reach = points[:, :2] @ plan.direction
            assert float(plan.edge_point @ plan.direction) >= float(obj.pose.position[:2] @ plan.direction)
            assert float(plan.push_point @ plan.direction) == pytest.approx(float(reach.min()), abs=1e-9)
            lever, above = plan.width / 2, plan.height / 2
            assert above == pytest.approx(resting_height(obj.mesh, obj.pose.orientation), abs=1e-6)
            assert plan.balance_angle == pytest.approx(math.atan2(lever, above))
            assert plan.stands_up == (poses[j].height > poses[i].height + 5e-4)
            checked += 1
    assert checked >= 12


def test_standing_a_mesh_up_is_refused_before_anything_moves() -> None:
    spec = _scene("duck", 0)  # on its side (37%), to upright (9%): its centre would rise from 3.0 to 4.7 cm
    world, arm = world_and_arm(spec)
    try:
        pose = world.get_pose("duck")
        step = PlanStep(primitive=Primitive.rotate, object="duck", params={"place": "target"})
        result = run_step(world, arm, StepRequest(step_id="r", step=step, subgoal=_subgoal(spec, pose, 3)))
        assert result.code is ErrorCode.push_stalled and "stands it up" in result.message
        assert world.get_pose("duck").position == pytest.approx(pose.position, abs=1e-4)
    finally:
        arm.close()
        world.close()


def test_a_mesh_is_no_longer_refused_and_an_upright_duck_is_tipped_onto_its_side() -> None:
    spec = _scene("duck", 3)  # upright (9%), tipped 102 degrees onto its second likeliest pose (24%)
    world, arm = world_and_arm(spec)
    try:
        pose = world.get_pose("duck")
        goal = _subgoal(spec, pose, 1)
        step = PlanStep(primitive=Primitive.rotate, object="duck", params={"place": "target"})
        result = run_step(world, arm, StepRequest(step_id="r", step=step, subgoal=goal))
        assert result.code is not ErrorCode.invalid_plan
        assert result.success, result.message
        after = world.get_pose("duck")
        assert math.degrees(face_error(spec.objects[0], after.orientation, goal.orientation)) <= 15.0
    finally:
        arm.close()
        world.close()
