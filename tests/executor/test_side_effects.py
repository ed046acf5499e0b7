"""Side effects: an object leaving the table is object_fell by name at once; moved neighbours are in the result."""

from __future__ import annotations

import math

from adaptpnp.benchmarks import get
from adaptpnp.contracts import Pose, SceneSpec, StepRequest
from adaptpnp.contracts.plan import PlanStep, Primitive
from adaptpnp.errors import ErrorCode
from adaptpnp.geometry import quat_from_yaw
from services.executor import driver as driver_module
from services.executor.driver import SimDriver
from services.executor.skills import SkillResult
from services.gateway.jobs.evaluation import evaluate_target


def two_box_scene() -> SceneSpec:
    """The Box scene (seed 0, lying) with a small 'crate' standing well clear of it."""
    spec = get("box").make_scene(0)
    crate = spec.objects[0].model_copy(
        update={"name": "crate", "size": (0.06, 0.06, 0.06), "mass": 0.2, "pose": Pose(position=(0.3, 0.3, 0.03))}
    )
    return SceneSpec.model_validate(
        {**spec.model_dump(), "objects": [*spec.model_dump()["objects"], crate.model_dump()]}
    )


def test_a_neighbour_off_the_table_turns_a_successful_step_into_object_fell(monkeypatch) -> None:
    spec = two_box_scene()
    drv = SimDriver(spec)
    try:

        def shove_crate_off(world, arm, request, *, seed):  # a skill that succeeds but knocks the crate away
            world.set_pose("crate", Pose(position=(0.3, 0.75, 0.03)))
            world.step(5)
            return SkillResult.ok("pushed", actions=1)

        monkeypatch.setattr(driver_module, "run_step", shove_crate_off)
        monkeypatch.setattr(SimDriver, "_go_home", lambda self: None)
        request = StepRequest(
            step_id="s1", step=PlanStep(primitive=Primitive.push, object="box"), subgoal=spec.target.pose
        )
        result = drv.execute(request, seed=0)
        assert not result.success and result.code is ErrorCode.object_fell
        assert "'crate'" in result.message and "beyond the edge" in result.message
    finally:
        drv.close()


def test_nothing_off_the_table_leaves_the_result_alone(monkeypatch) -> None:
    drv = SimDriver(two_box_scene())
    try:
        monkeypatch.setattr(driver_module, "run_step", lambda *a, **k: SkillResult.ok("done"))
        monkeypatch.setattr(SimDriver, "_go_home", lambda self: None)
        spec = drv.spec
        request = StepRequest(
            step_id="s1", step=PlanStep(primitive=Primitive.push, object="box"), subgoal=spec.target.pose
        )
        assert drv.execute(request, seed=0).success
    finally:
        drv.close()


def test_the_result_lists_non_target_objects_that_moved() -> None:
    spec = two_box_scene()
    final = {o.name: o.pose for o in spec.objects}
    final["box"] = spec.target.pose
    assert evaluate_target(spec, final).moved_objects == []
    final["crate"] = Pose(position=(0.3, 0.315, 0.03), orientation=quat_from_yaw(math.radians(5)))  # 1.5 cm, 5 deg
    assert evaluate_target(spec, final).moved_objects == []
    final["crate"] = Pose(position=(0.3, 0.33, 0.03))
    verdict = evaluate_target(spec, final)
    assert [m.name for m in verdict.moved_objects] == ["crate"] and abs(
        verdict.moved_objects[0].distance_m - 0.03
    ) < 1e-6
    assert verdict.success and "also moved: crate" in verdict.message
    final["crate"] = Pose(position=(0.3, 0.3, 0.03), orientation=quat_from_yaw(math.radians(30)))
    moved = evaluate_target(spec, final).result(success=True, replans=0, message="").moved_objects
    assert moved[0].name == "crate" and abs(moved[0].rotation_deg - 30.0) < 0.1


def test_an_object_held_by_a_fixture_past_the_edge_has_not_fallen() -> None:
    """A crate resting on a ledge fixture beyond the table's edge (as the Slot task's card stands in its slot)."""
    from adaptpnp.sim.world import World
    from services.executor.skills.base import objects_off_table

    base = two_box_scene().model_dump(mode="json")
    ledge = {"name": "ledge", "size": [0.2, 0.3, 0.02], "pose": {"position": [1.1, 0.3, -0.04]}}
    base["fixtures"] = [ledge]
    spec = SceneSpec.model_validate(base)
    with World(spec) as world:
        world.set_pose("crate", Pose(position=(1.1, 0.3, -0.03 + 0.03 + 0.0005)))
        world.settle(["crate"], max_steps=240)
        assert objects_off_table(world) == []
        world.set_pose("crate", Pose(position=(1.1, 0.7, -0.3)))  # off the ledge, falling
        world.step(2)
        (message,) = objects_off_table(world)
        assert "'crate' fell off the table" in message
