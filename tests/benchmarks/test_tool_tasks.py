"""Tool use: compound bodies, the tool skill's geometry, and the two tool tasks end to end on the executor.

The task tests drive the executor's episode API (``EpisodeManager``: create, observe, execute) with the
oracle skill sequence, the push step's sub-goal sampled by the real twin around the target region's
centre. The "direct" tests prove each task needs the tool: a direct grasp-and-move fails with
``out_of_reach`` on every seed.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pybullet as p
import pytest

from adaptpnp.benchmarks import get
from adaptpnp.benchmarks.common import relabel_axes
from adaptpnp.benchmarks.tool_hook import make_hook
from adaptpnp.benchmarks.tool_hook import oracle_plan as hook_oracle
from adaptpnp.benchmarks.tool_pusher import make_pusher
from adaptpnp.benchmarks.tool_pusher import oracle_plan as pusher_oracle
from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.execution import EpisodeCreate, StepRequest
from adaptpnp.contracts.plan import PlanStep, Primitive
from adaptpnp.contracts.scene import ObjectSpec, SceneSpec
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import quat_angle, quat_from_axis_angle, quat_from_yaw, quat_multiply
from adaptpnp.sim.world import World
from adaptpnp.tools import tool_pose_of
from services.executor.episodes import EpisodeManager
from services.executor.skills.planar import footprint
from services.executor.skills.tool import ToolConfig, plan_stroke, tool_geometry
from services.twin.pipeline import sample

SEEDS = range(10)
TOOLS = {"tool_hook": "hook", "tool_pusher": "pusher"}


# -- compound bodies ------------------------------------------------------------------------------


def test_a_compound_body_must_give_its_parts_bounding_box_centred_on_the_origin() -> None:
    hook = make_hook()
    assert hook.size == pytest.approx((0.46, 0.15, 0.025))
    assert hook.symmetries() == [(0.0, 0.0, 0.0, 1.0)]  # an L has no symmetry
    bad_size = hook.model_dump()
    bad_size["size"] = (0.5, 0.15, 0.025)
    with pytest.raises(ValueError, match="bounding box has size"):
        ObjectSpec.model_validate(bad_size)
    off_centre = hook.model_dump()
    off_centre["parts"] = [
        {"size": (0.46, 0.025, 0.025), "pose": {"position": (0.0, 0.0, 0.0)}},
        {"size": (0.025, 0.15, 0.025), "pose": {"position": (0.2175, 0.0625, 0.0)}},
    ]
    with pytest.raises(ValueError, match="centred at"):
        ObjectSpec.model_validate(off_centre)
    far = hook.model_dump()
    far["parts"] = [
        {"size": (0.1, 0.1, 0.1), "pose": {"position": (1.7e308, 0.0, 0.0)}},
        {"size": (0.1, 0.1, 0.1), "pose": {"position": (-1.7e308, 0.0, 0.0)}},
    ]
    with pytest.raises(ValueError, match="too far"):
        ObjectSpec.model_validate(far)
    cyl = hook.model_dump()
    cyl["shape"] = "cylinder"
    with pytest.raises(ValueError, match="must have shape 'box'"):
        ObjectSpec.model_validate(cyl)


def test_the_table_penetration_check_uses_the_compounds_bounding_box() -> None:
    spec = get("tool_hook").make_scene(0)
    hook = spec.objects[1]
    sunk = hook.model_copy(update={"pose": Pose(position=(0.55, -0.25, 0.008))})
    with pytest.raises(ValueError, match="into the table"):
        type(spec).model_validate({**spec.model_dump(), "objects": [spec.objects[0].model_dump(), sunk.model_dump()]})


def test_the_world_builds_an_l_that_collides_as_two_boxes_not_as_its_bounding_box() -> None:
    spec = get("tool_hook").make_scene(0)
    with World(spec) as world:
        assert world.settle(max_steps=480)
        pose = world.get_pose("hook")
        assert pose.position[2] == pytest.approx(0.0125, abs=0.002)  # lies flat on the table
        bid, cid = world.body_id("hook"), world.client
        # a ray straight down through the L's empty corner passes the hook; one through the blade hits it
        empty = (0.55 - 0.05, -0.25 + 0.03)
        blade = (0.55 + 0.2175, -0.25 + 0.03)
        hits = p.rayTestBatch([(*empty, 0.2), (*blade, 0.2)], [(*empty, 0.001), (*blade, 0.001)], physicsClientId=cid)
        assert hits[0][0] != bid
        assert hits[1][0] == bid


# -- tool geometry --------------------------------------------------------------------------------


def test_tool_geometry_tells_a_hook_from_a_pusher() -> None:
    hook = tool_geometry(make_hook())
    assert hook.kind == "hook" and hook.side == 1.0
    assert hook.face_x == pytest.approx(0.23 - 0.025)  # the blade's inner face pulls
    assert hook.handle_width == pytest.approx(0.025)
    assert hook.grasp == pytest.approx((-0.23 + 0.05, -0.0625))
    pusher = tool_geometry(make_pusher())
    assert pusher.kind == "pusher" and pusher.face_x == pytest.approx(0.16)
    assert pusher.lane_y == pytest.approx((-0.05, 0.05))
    stick = ObjectSpec(name="stick", size=(0.4, 0.03, 0.03), mass=0.1, pose=Pose(position=(0.5, 0, 0.015)))
    assert tool_geometry(stick).kind == "pusher"
    cube = ObjectSpec(name="cube", size=(0.05, 0.05, 0.05), mass=0.1, pose=Pose(position=(0.5, 0, 0.025)))
    with pytest.raises(ValueError, match="no shaft"):
        tool_geometry(cube)


#: Relabellings of a tool's body frame (new axes onto old): shaft along body y, thickness along body y, body z
#: pointing down (the same tool described upside down), and a turn about all three axes.
RELABELS = {
    "shaft along y": quat_from_axis_angle((0.0, 0.0, 1.0), math.pi / 2),
    "thin along y": quat_from_axis_angle((1.0, 0.0, 0.0), math.pi / 2),
    "z down": quat_from_axis_angle((1.0, 0.0, 0.0), math.pi),
    "all turned": quat_multiply(
        quat_from_axis_angle((0.0, 0.0, 1.0), math.pi / 2), quat_from_axis_angle((1.0, 0.0, 0.0), -math.pi / 2)
    ),
}


def relabelled_scene(name: str, seed: int, relabel: str):  # type: ignore[no-untyped-def]
    """The task's scene with its tool described in another body frame: physically the same tool, same place."""
    spec = get(name).make_scene(seed)
    tool = TOOLS[name]
    objects = [relabel_axes(o, RELABELS[relabel]) if o.name == tool else o for o in spec.objects]
    return type(spec).model_validate({**spec.model_dump(), "objects": [o.model_dump() for o in objects]})


@pytest.mark.parametrize("relabel", sorted(RELABELS))
@pytest.mark.parametrize("name", sorted(TOOLS))
def test_a_tools_geometry_does_not_depend_on_which_body_axes_describe_it(name: str, relabel: str) -> None:
    """Same tool, other axis labels: the same kind, grip, working face and lane, and its tool frame lies in the
    world where the benchmark tool's body frame lies (the benchmark tool's tool frame is its body frame)."""
    tool = TOOLS[name]
    bench = get(name).make_scene(3).object(tool)
    other = relabelled_scene(name, 3, relabel).object(tool)
    assert other.size != bench.size or relabel == "z down"
    g0 = tool_geometry(bench, orientation=bench.pose.orientation)
    g1 = tool_geometry(other, orientation=other.pose.orientation)
    assert g0.frame == (0.0, 0.0, 0.0, 1.0)
    assert (g1.kind, g1.side) == (g0.kind, g0.side)
    for field in ("grasp", "face_x", "lane_y", "shaft_inner_y", "handle_width", "height"):
        assert getattr(g1, field) == pytest.approx(getattr(g0, field), abs=1e-9), field
    pos, orn = tool_pose_of(g1, other.pose.as_tuple())
    assert pos == pytest.approx(bench.pose.position, abs=1e-12)
    assert quat_angle(orn, bench.pose.orientation) < 1e-9


@pytest.mark.parametrize("yaw", [0.0, 0.4, -0.5])
def test_a_hook_stroke_puts_the_blade_behind_the_object_and_the_shaft_beside_it(yaw: float) -> None:
    block = ObjectSpec(name="block", size=(0.06, 0.06, 0.05), mass=0.2, pose=Pose(position=(0.95, 0.02, 0.025)))
    pose = Pose(position=(0.95, 0.02, 0.025), orientation=quat_from_yaw(yaw))
    hull = footprint(block, pose)
    center = np.array([0.95, 0.02])
    target = np.array([0.7, -0.03])
    geom = tool_geometry(make_hook())
    cfg = ToolConfig()
    stroke = plan_stroke(geom, hull, center, target, 0.05, cfg)
    u = (target - center) / np.linalg.norm(target - center)
    f = -u  # the hook points away from where it pulls
    yv = np.array([-f[1], f[0]])
    assert stroke.yaw == pytest.approx(math.atan2(f[1], f[0]))
    face = stroke.start + f * geom.face_x
    assert float(face @ u) == pytest.approx(float(np.min(hull @ u)) - cfg.gap_m)  # blade gap_m behind the object
    shaft_side = float(stroke.start @ yv) + geom.shaft_inner_y
    assert shaft_side == pytest.approx(float(np.min(hull @ yv)) - cfg.lateral_clearance_m)  # shaft beside it
    blade_end = float(stroke.start @ yv) + geom.lane_y[1]
    assert blade_end > float(np.max(hull @ yv))  # the blade spans the object
    assert np.allclose(stroke.end - stroke.start, u * (cfg.gap_m + 0.05))


def test_a_pusher_stroke_pushes_through_the_centre_from_behind() -> None:
    block = ObjectSpec(name="block", size=(0.06, 0.06, 0.05), mass=0.2, pose=Pose(position=(0.7, 0.0, 0.025)))
    hull = footprint(block, block.pose)
    center = np.array([0.7, 0.0])
    target = np.array([1.0, 0.04])
    geom = tool_geometry(make_pusher())
    stroke = plan_stroke(geom, hull, center, target, 0.05, ToolConfig())
    u = (target - center) / np.linalg.norm(target - center)
    face = stroke.start + u * geom.face_x
    assert float(face @ u) == pytest.approx(float(np.min(hull @ u)) - ToolConfig().gap_m)
    v = np.array([-u[1], u[0]])
    assert float((face - center) @ v) == pytest.approx(0.0, abs=1e-9)


# -- the tasks ------------------------------------------------------------------------------------


def test_both_tasks_are_reproducible_randomised_and_need_the_tool() -> None:
    for name, tool in TOOLS.items():
        task = get(name)
        assert task.kind == "tool_use"
        assert task.make_scene(3) == task.make_scene(3)
        specs = [task.make_scene(s) for s in SEEDS]
        xs = [s.objects[0].pose.position[0] for s in specs]
        centers = [s.target.region.center for s in specs]
        assert max(xs) - min(xs) > 0.03 and len({c[:2] for c in centers}) == 10
        for spec in specs:
            assert spec.target.region is not None and spec.object(tool).parts
            obj = spec.objects[0].pose.position
            region = spec.target.region.center
            if name == "tool_hook":  # the object beyond reach, the region within
                assert math.hypot(obj[0], obj[1]) > 0.9 and math.hypot(region[0], region[1]) < 0.8
            else:  # the object within reach, the region beyond
                assert math.hypot(obj[0], obj[1]) < 0.8 and math.hypot(region[0], region[1]) > 0.94


def _manager_episode(name: str, seed: int, spec: SceneSpec | None = None) -> tuple[EpisodeManager, str]:
    manager = EpisodeManager(max_episodes=1)
    episode = f"{name}-{seed}"
    scene = get(name).make_scene(seed) if spec is None else spec
    manager.create(EpisodeCreate(episode_id=episode, scene=scene, seed=seed))
    return manager, episode


def _step(manager: EpisodeManager, episode: str, k: int, step: PlanStep, subgoal: Pose | None):
    return manager.execute(episode, StepRequest(step_id=f"s{k}", step=step, subgoal=subgoal))


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_tool_hook_a_direct_grasp_of_the_object_is_out_of_reach(seed: int) -> None:
    manager, episode = _manager_episode("tool_hook", seed)
    try:
        pose = manager.observation(episode, depth=False).object_poses["block"]
        fb = _step(manager, episode, 0, PlanStep(primitive=Primitive.grasp, object="block"), pose)
        assert not fb.success
        assert fb.error is not None, fb
        assert fb.error.code is ErrorCode.out_of_reach, fb.error
    finally:
        manager.close()


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_tool_pusher_a_direct_grasp_and_move_cannot_reach_the_region(seed: int) -> None:
    manager, episode = _manager_episode("tool_pusher", seed)
    try:
        spec = get("tool_pusher").make_scene(seed)
        pose = manager.observation(episode, depth=False).object_poses["block"]
        grasped = _step(manager, episode, 0, PlanStep(primitive=Primitive.grasp, object="block"), pose)
        assert grasped.success, grasped.error  # the object itself is within reach ...
        goal = Pose(position=spec.target.region.center, orientation=pose.orientation)
        fb = _step(
            manager, episode, 1, PlanStep(primitive=Primitive.moveto, object="block", params={"place": "target"}), goal
        )
        assert not fb.success  # ... the region is not
        assert fb.error is not None and fb.error.code is ErrorCode.out_of_reach, fb.error
    finally:
        manager.close()


def _twin_subgoal(spec, poses: dict[str, Pose], step: PlanStep, seed: int) -> Pose:
    """The sub-goal the pipeline would pick: the twin's feasible candidate nearest the region centre."""
    assert spec.target.region is not None
    anchor = tuple(spec.target.region.center)
    result = sample(
        SampleRequest(
            scene=spec, object_poses=poses, step=step, anchor=anchor, n_candidates=32, render=False, seed=seed
        )
    )
    assert result.candidates, result.rejected
    return min(result.candidates, key=lambda c: math.dist(c.pose.position[:2], anchor[:2])).pose


def run_oracle(name: str, seed: int, spec: SceneSpec | None = None) -> tuple[bool, float, list[str]]:
    """Drive the task's oracle plan through the executor (on ``spec``, by default the task's scene of ``seed``);
    (object inside the region, wall seconds, errors)."""
    t0 = time.perf_counter()
    spec = get(name).make_scene(seed) if spec is None else spec
    manager, episode = _manager_episode(name, seed, spec)
    errors: list[str] = []
    try:
        obs = manager.observation(episode, depth=False)
        plan = (hook_oracle if name == "tool_hook" else pusher_oracle)(obs.description)
        poses = obs.object_poses
        for k, step in enumerate(plan.steps):
            subgoal = _twin_subgoal(spec, poses, step, seed) if step.primitive is Primitive.push else None
            fb = _step(manager, episode, k, step, subgoal)
            poses = fb.object_poses
            if not fb.success:
                errors.append(f"{step.label()}: {fb.error.code.value if fb.error else '?'}")
                break
        assert spec.target.region is not None
        inside = spec.target.region.contains(poses[spec.target.object].position)
        return inside and not errors, time.perf_counter() - t0, errors
    finally:
        manager.close()


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(TOOLS))
def test_the_oracle_plan_through_the_executor_succeeds_on_seeds_0_to_9(name: str) -> None:
    outcomes = [run_oracle(name, seed) for seed in SEEDS]
    rows = zip(SEEDS, outcomes, strict=True)
    report = ", ".join(f"seed {s}: {'ok' if ok else errs} {wall:.1f} s" for s, (ok, wall, errs) in rows)
    successes = sum(ok for ok, _, _ in outcomes)
    assert successes >= 9, report
    assert max(wall for _, wall, _ in outcomes) < 40.0, report


def test_one_tool_hook_episode_through_the_executor_fits_the_budget() -> None:
    ok, wall, errors = run_oracle("tool_hook", 11)
    assert ok, errors
    assert wall < 40.0


# -- failure modes ----------------------------------------------------------------------------------


def _pusher_world(**changes) -> tuple[World, object]:  # type: ignore[no-untyped-def]
    from services.executor.arm import Arm

    spec = get("tool_pusher").make_scene(0)
    spec = spec.model_copy(update=changes) if changes else spec
    world = World(spec)
    arm = Arm(world, seed=0)
    world.settle(max_steps=240)
    return world, arm


def _region_goal() -> Pose:
    region = get("tool_pusher").make_scene(0).target.region
    assert region is not None
    return Pose(position=region.center)


@pytest.mark.slow
def test_a_slippery_heavy_tool_is_reported_slipped_at_the_grasp() -> None:
    from services.executor.skills.tool import tool_push

    spec = get("tool_pusher").make_scene(0)
    tool = spec.objects[1].model_copy(update={"friction": 0.05, "mass": 2.0})
    world, arm = _pusher_world(objects=[spec.objects[0], tool])
    with world:
        result = tool_push(world, arm, "block", _region_goal(), "pusher")  # type: ignore[arg-type]
        assert result.code is ErrorCode.slipped, result.message


@pytest.mark.slow
def test_a_tool_turned_in_the_hand_is_reported_slipped() -> None:
    from adaptpnp.geometry import quat_multiply
    from services.executor.skills.tool import tool_push

    world, arm = _pusher_world()
    with world:
        here = world.get_pose("block")
        first = tool_push(world, arm, "block", here, "pusher")  # type: ignore[arg-type]
        assert first.success and arm.holding == "pusher", first.message  # grasped; already at the sub-goal
        tool = world.get_pose("pusher")
        world.set_pose(
            "pusher", Pose(position=tool.position, orientation=quat_multiply(quat_from_yaw(0.4), tool.orientation))
        )
        refuse = ToolConfig(max_regrasps=0)
        result = tool_push(world, arm, "block", _region_goal(), "pusher", config=refuse)  # type: ignore[arg-type]
        assert result.code is ErrorCode.slipped and "turned" in result.message, result.message


@pytest.mark.slow
def test_a_tool_that_slipped_in_the_hand_is_set_down_and_grasped_again() -> None:
    """The slip is seen from the measured tool pose; the recovery re-grasps it and the stroke goes on."""
    from adaptpnp.geometry import quat_multiply
    from services.executor.skills.tool import tool_push

    world, arm = _pusher_world()
    with world:
        here = world.get_pose("block")
        assert tool_push(world, arm, "block", here, "pusher").success  # type: ignore[arg-type]
        tool = world.get_pose("pusher")
        world.set_pose(
            "pusher", Pose(position=tool.position, orientation=quat_multiply(quat_from_yaw(0.4), tool.orientation))
        )
        goal = _region_goal()
        result = tool_push(world, arm, "block", goal, "pusher", position_tolerance_m=0.03)  # type: ignore[arg-type]
        assert any("grasped it again" in line for line in result.log), result.log
        assert result.success, result.message
        assert arm.holding == "pusher"


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(TOOLS))
def test_a_tool_described_with_other_axes_does_the_same_job(name: str) -> None:
    """The oracle plan with the tool relabelled (before: 'no shaft along its body x axis', or 'does not lie flat'
    for the tool described upside down) succeeds where the benchmark tool does."""
    rows = []
    for seed, relabel in ((0, "shaft along y"), (1, "z down"), (2, "all turned")):
        ok, _, errors = run_oracle(name, seed, relabelled_scene(name, seed, relabel))
        rows.append((seed, relabel, ok, errors))
    assert all(ok for _, _, ok, _ in rows), rows


def long_hook_scene(seed: int, scale: float = 1.5):  # type: ignore[no-untyped-def]
    """The Tool Hook scene with the hook's shaft ``scale`` times as long (its handle's end where it was)."""
    from adaptpnp.benchmarks.tool_hook import hook_parts, tool_object

    spec = get("tool_hook").make_scene(seed)
    length = 0.46 * scale
    size, parts = hook_parts(length, 0.15, 0.025)
    hook = tool_object("hook", size, parts, (0.32 + length / 2, -0.25, 0.0), color=(0.25, 0.35, 0.8, 1.0))
    return spec.model_copy(update={"objects": [hook if o.name == "hook" else o for o in spec.objects]})


def test_a_long_hook_is_gripped_by_its_geometry_not_a_fixed_offset() -> None:
    bench = tool_geometry(get("tool_hook").make_scene(0).object("hook"))
    long = tool_geometry(long_hook_scene(0).object("hook"))
    assert bench.grasp[0] == pytest.approx(-0.23 + 0.05)  # the benchmark hook: 5 cm from its end, as before
    # the 0.69 m hook: the face stays 0.41 m beyond the grip (the hand within its range), the weight's lever short
    assert long.face_x - long.grasp[0] == pytest.approx(0.41)
    assert abs(long.grasp[0]) < 0.18 + 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(3))
def test_a_long_hook_pulls_the_block_into_the_region(seed: int) -> None:
    """A hook 1.5 times as long, gripped 5 cm from its end, slipped out of the fingers at the lift every time."""
    from services.executor.arm import Arm
    from services.executor.skills.tool import tool_push

    spec = long_hook_scene(seed)
    region = spec.target.region
    assert region is not None
    world = World(spec)
    arm = Arm(world, seed=seed)
    world.settle(max_steps=240)
    with world:
        result = tool_push(world, arm, "block", Pose(position=region.center), "hook", position_tolerance_m=0.03)
        assert result.success, result.message
        assert region.contains(world.get_pose("block").position)


@pytest.mark.slow
def test_an_object_jammed_against_a_wall_stalls_the_tool() -> None:
    from adaptpnp.contracts.scene import FixtureSpec
    from services.executor.skills.tool import tool_push

    block = get("tool_pusher").make_scene(0).objects[0].pose.position
    wall = FixtureSpec(name="wall", size=(0.02, 0.4, 0.08), pose=Pose(position=(block[0] + 0.08, block[1], 0.04)))
    world, arm = _pusher_world(fixtures=[wall])
    with world:
        result = tool_push(world, arm, "block", _region_goal(), "pusher")  # type: ignore[arg-type]
        assert result.code is ErrorCode.push_stalled, result.message
        assert world.get_pose("block").position[0] < block[0] + 0.08  # it never passed the wall


@pytest.mark.slow
def test_a_sub_goal_beyond_the_tools_reach_and_a_spent_budget_are_reported() -> None:
    from services.executor.skills.tool import tool_push

    world, arm = _pusher_world()
    with world:
        far = tool_push(world, arm, "block", Pose(position=(1.15, 0.0, 0.025)), "pusher")  # type: ignore[arg-type]
        assert far.code is ErrorCode.out_of_reach, far.message
    world, arm = _pusher_world()
    with world:
        late = tool_push(world, arm, "block", _region_goal(), "pusher", time_budget_s=6.0)  # type: ignore[arg-type]
        assert late.code is ErrorCode.timeout, late.message
        unknown = tool_push(world, arm, "block", _region_goal(), "nothing")  # type: ignore[arg-type]
        assert unknown.code is ErrorCode.invalid_request and "movable objects" in unknown.message
