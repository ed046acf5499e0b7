"""A mesh carried to a resting pose is set down by its contact shape's lowest point, not its bounding box's: the
bounding box's corner stands 1.2-3.1 cm under the hull for the bunny, duck and teddy on their likeliest poses,
and a mesh set down by it was dropped from that high."""

from __future__ import annotations

import pytest

from adaptpnp.contracts import SceneSpec
from adaptpnp.contracts.execution import EpisodeCreate, StepRequest
from adaptpnp.contracts.plan import PlanStep, Primitive
from adaptpnp.geometry import box_corners
from adaptpnp_cli.mesh_scenes import mesh_scene
from services.executor.episodes import EpisodeManager
from services.executor.skills.base import lowest_point_z
from services.executor.skills.moveto import PLACE_CLEARANCE_M


@pytest.mark.parametrize("asset", ["bunny", "duck", "teddy"])
def test_the_lowest_point_of_a_mesh_is_its_hulls(asset: str) -> None:
    spec = SceneSpec.model_validate(mesh_scene(asset, 1, rest=0)["scene"]["spec"])
    obj = spec.objects[0]
    assert obj.mesh is not None
    assert lowest_point_z(obj, obj.pose) == pytest.approx(spec.table.height, abs=1e-6)  # it rests there
    corners = box_corners(obj.pose.position, obj.pose.orientation, obj.size)
    assert corners[:, 2].min() < spec.table.height - 0.01  # the bounding box would say 1 cm under


def test_a_bunny_on_its_side_is_carried_down_to_just_above_the_table() -> None:
    spec = SceneSpec.model_validate(mesh_scene("bunny", 0, rest=0)["scene"]["spec"])
    obj = spec.objects[0]
    assert spec.target.pose is not None
    manager = EpisodeManager(max_episodes=1)
    manager.create(EpisodeCreate(episode_id="bunny", scene=spec, seed=0))
    try:
        for i, (primitive, subgoal) in enumerate([(Primitive.grasp, None), (Primitive.moveto, spec.target.pose)]):
            step = PlanStep(primitive=primitive, object=obj.name)
            fb = manager.execute("bunny", StepRequest(step_id=f"s{i}", step=step, subgoal=subgoal))
            assert fb.success, fb.error
        held = manager.observation("bunny", depth=False).object_poses[obj.name]
    finally:
        manager.delete("bunny")
    gap = lowest_point_z(obj, held) - spec.table.height
    assert 0.0 <= gap <= PLACE_CLEARANCE_M + 0.004  # before: about 1.7 cm above it
