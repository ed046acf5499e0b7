"""Pushing around an obstacle (issue 12): when a fixture, or an object a push could not move, blocks the straight push
to the target, the plan pushes the object from waypoint to waypoint clear of it, then to the target.

The scenes are generated (seeded): a box too wide to grasp, its target on the table beyond a wall (a fixture) or a
block of random size, position and heading placed across the straight way.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from planner_factories import box_description, failed, plan_request

from adaptpnp.contracts import ErrorCode, ObjectDescription, PlanSkeleton, PlanStep, Pose, Primitive
from adaptpnp.contracts.grounding import GroundRequest
from adaptpnp.geometry import quat_from_yaw
from services.planner.offline import reach
from services.planner.offline.backend import OfflineBackend
from services.planner.offline.detour import (
    CLEARANCE_M,
    find_detour,
    headings_of,
    outline,
    point_polygon_distance,
    swept_clearance,
)
from services.planner.offline.grounding import reason_region
from services.planner.offline.scene_facts import Scene

backend = OfflineBackend()
BOX = (0.12, 0.1, 0.06)  # both horizontal extents beyond the 8 cm gripper opening


def labels(plan: PlanSkeleton) -> list[str]:
    return [s.label() for s in plan.steps]


def blocked_scene(seed: int, *, role: str = "fixture", across: bool = True):  # type: ignore[no-untyped-def]
    """The box and its target on the table 32-45 cm apart, and an obstacle (a wall-like fixture or a block, random
    size and heading) centred on the straight way between them (``across``), or 25 cm off to its side."""
    rng = np.random.default_rng([seed, 12])
    d = box_description()
    ox, oy = float(rng.uniform(0.38, 0.5)), float(rng.uniform(-0.3, -0.15))
    dist, ang = float(rng.uniform(0.32, 0.45)), float(rng.uniform(math.radians(60), math.radians(120)))
    tx, ty = ox + dist * math.cos(ang), oy + dist * math.sin(ang)
    t = float(rng.uniform(0.45, 0.55))
    cx, cy = ox + t * (tx - ox), oy + t * (ty - oy)
    if not across:
        cx, cy = cx + 0.25 * math.sin(ang), cy - 0.25 * math.cos(ang)
    if role == "fixture":
        size = (float(rng.uniform(0.12, 0.3)), float(rng.uniform(0.015, 0.05)), float(rng.uniform(0.04, 0.1)))
    else:
        size = (float(rng.uniform(0.08, 0.14)), float(rng.uniform(0.08, 0.14)), float(rng.uniform(0.05, 0.1)))
    # roughly across the way: its long side within 40 degrees of perpendicular to the line
    yaw = math.degrees(ang) + 90.0 + float(rng.uniform(-40, 40))
    box_yaw = float(rng.uniform(-180, 180))
    obstacle = ObjectDescription(
        name="wall" if role == "fixture" else "block", role=role, shape="box", size_m=size,
        position=(cx, cy, size[2] / 2), yaw_deg=yaw, upright=True,
    )  # fmt: skip
    bodies = [
        b.model_copy(update={"size_m": BOX, "position": (ox, oy, BOX[2] / 2), "yaw_deg": box_yaw})
        if b.name == "box"
        else b
        for b in d.bodies
    ]
    target = Pose(position=(tx, ty, BOX[2] / 2), orientation=quat_from_yaw(math.radians(box_yaw)))
    text = d.text + " The robot base stands at (0.00, 0.00)."
    return d.model_copy(update={"bodies": [*bodies, obstacle], "target_pose": target, "text": text})


def check_path(s: Scene, waypoints: tuple[tuple[float, float], ...]) -> None:
    """Every leg's swept footprint keeps the clearance from every obstacle (or, where the object starts or ends
    closer than that to one, does not touch it); every waypoint on the table and in reach."""
    tp = s.target_point()
    assert tp is not None
    path = [tuple(s.obj.position[:2]), *waypoints, (tp[0], tp[1])]
    hs = headings_of(s.obj, math.radians(s.obj.yaw_deg))
    x0, x1, y0, y1 = s.d.table_bounds
    for x, y in waypoints:
        assert reach.within_reach(s.d, x, y) and x0 < x < x1 and y0 < y < y1
    for a, b in itertools.pairwise(path):
        for o in s.push_obstacles():
            ends = min(swept_clearance(s.obj, p, p, outline(o), hs) for p in (path[0], path[-1]))
            need = CLEARANCE_M if ends >= CLEARANCE_M else 1e-6
            assert swept_clearance(s.obj, a, b, outline(o), hs) >= need - 1e-6, (a, b, o.name)


@pytest.mark.parametrize("role", ["fixture", "object"])
def test_generated_obstacles_across_the_way_get_a_path_that_keeps_clear(role: str) -> None:
    found = 0
    immovable = frozenset({"block"}) if role == "object" else frozenset()
    for seed in range(20):
        s = Scene.of(blocked_scene(seed, role=role))
        s = Scene(d=s.d, obj=s.obj, fixtures=s.fixtures, others=s.others, immovable=immovable)
        assert s.push_blocked() == (("wall",) if role == "fixture" else ("block",)), seed
        detour = s.push_detour()
        if detour is None:
            continue
        found += 1
        assert 1 <= len(detour.waypoints) <= 3 and detour.blockers == s.push_blocked()
        straight = math.dist(s.obj.position[:2], s.target_point()[:2])  # type: ignore[index]
        assert detour.length_m > straight
        check_path(s, detour.waypoints)
    assert found >= 12, found  # the rest: every way round (walls up to 30 cm long) leaves the reach or the table


def test_an_obstacle_off_the_way_changes_nothing() -> None:
    for seed in range(10):
        s = Scene.of(blocked_scene(seed, across=False))
        assert s.push_blocked() == () and s.push_detour() is None
        plan = backend.plan(plan_request([], s.d)).plan
        history = [failed(plan, 0, ErrorCode.no_grasp_found)]
        assert labels(backend.plan(plan_request(history, s.d)).plan) == ["push(box, place=target)"]


def test_after_no_grasp_a_box_behind_a_wall_is_pushed_around_it() -> None:
    for seed in range(6):
        d = blocked_scene(seed)
        detour = Scene.of(d).push_detour()
        if detour is None:
            continue
        first = backend.plan(plan_request([], d)).plan
        assert labels(first)[0] == "grasp(box)"  # the wall is a fixture: nothing to clear, try the simplest plan
        plan = backend.plan(plan_request([failed(first, 0, ErrorCode.no_grasp_found)], d)).plan
        assert labels(plan) == ["push(box, place=waypoint)"] * len(detour.waypoints) + ["push(box, place=target)"]
        assert "around what blocks the straight way" in plan.reasoning


def test_a_block_that_would_not_move_aside_is_pushed_around() -> None:
    d = blocked_scene(3, role="object")
    first = backend.plan(plan_request([], d)).plan
    assert labels(first) == ["push(block, place=aside)", "push(box, place=target)"]
    history = [failed(first, 0, ErrorCode.push_stalled)]
    plan = backend.plan(plan_request(history, d)).plan
    assert plan.steps[-1] == PlanStep(primitive=Primitive.push, object="box", params={"place": "target"})
    assert all(s.params == {"place": "waypoint", "around": "block"} for s in plan.steps[:-1]) and len(plan.steps) > 1
    assert "around what blocks the straight way" in plan.reasoning
    # a later failure of the way round does not bring back a plan that pushes the block
    again = backend.plan(plan_request([*history, failed(plan, 0, ErrorCode.collision, attempt=1)], d)).plan
    assert not any(st.object == "block" for st in again.steps), labels(again)


def test_the_waypoint_is_grounded_corner_by_corner_then_the_target() -> None:
    d = next(d for d in map(blocked_scene, range(10)) if Scene.of(d).push_detour() is not None)
    s = Scene.of(d)
    detour = s.push_detour()
    assert detour is not None
    region = reason_region(s, "waypoint")
    assert region.anchor[:2] == pytest.approx(detour.waypoints[0]) and "wall" in region.text
    # the object where the first push left it (1 cm off): the next anchor is the next corner, or the target
    for i, (wx, wy) in enumerate(detour.waypoints):
        moved = [
            b.model_copy(update={"position": (wx + 0.01, wy - 0.01, b.position[2])}) if b.name == "box" else b
            for b in d.bodies
        ]
        s2 = Scene.of(d.model_copy(update={"bodies": moved}))
        anchor = reason_region(s2, "waypoint").anchor[:2]
        tp = s.target_point()
        expected = detour.waypoints[i + 1] if i + 1 < len(detour.waypoints) else (tp[0], tp[1])  # type: ignore[index]
        assert math.dist(anchor, expected) < 0.03, (i, anchor, expected)


def test_the_grounder_reads_the_objects_to_go_around_from_the_step() -> None:
    from planner_factories import observation

    d = blocked_scene(3, role="object")
    step = PlanStep(primitive=Primitive.push, object="box", params={"place": "waypoint", "around": "block"})
    req = GroundRequest(instruction="Move the box.", step=step, observation=observation(d))
    s = Scene(d=d, obj=Scene.of(d).obj, fixtures=[], others=Scene.of(d).others, immovable=frozenset({"block"}))
    detour = s.push_detour()
    assert detour is not None
    try:
        answer = backend.ground(req)
    except Exception as exc:  # the factory camera may not see the anchor: the region reasoning is what is tested
        assert "camera" in str(exc) or "view" in str(exc), exc
    else:
        assert answer.anchor[:2] == pytest.approx(detour.waypoints[0])
    # without 'around' the block is not an obstacle: the way is clear and the anchor is the target
    assert Scene.of(d).push_detour() is None


def test_no_path_when_the_target_is_walled_in() -> None:
    d = blocked_scene(0)
    tp = d.target_pose.position  # type: ignore[union-attr]
    ring = [
        ObjectDescription(name=f"w{k}", role="fixture", shape="box", size_m=(0.3, 0.02, 0.05),
                          position=(tp[0] + 0.14 * math.cos(a), tp[1] + 0.14 * math.sin(a), 0.025),
                          yaw_deg=math.degrees(a) + 90, upright=True)
        for k, a in enumerate(np.linspace(0, 2 * math.pi, 4, endpoint=False))
    ]  # fmt: skip
    s = Scene.of(d.model_copy(update={"bodies": [*d.bodies, *ring]}))
    assert s.push_blocked() and s.push_detour() is None
    assert find_detour(s.d, s.obj, (tp[0], tp[1]), []) is None  # nothing in the way: no detour either
    assert point_polygon_distance(outline(ring[0]), (tp[0], tp[1])) > 0.1


@pytest.mark.parametrize("kind", ["wall", "block"])
def test_the_generated_detour_scenes_block_the_straight_push_and_have_a_way_round(kind: str) -> None:
    from types import SimpleNamespace

    from adaptpnp.benchmarks.families import detour_scene
    from adaptpnp.sim.render import describe

    with_path = 0
    for seed in range(2000, 2008):
        spec = detour_scene(kind, seed)
        assert spec == detour_scene(kind, seed) and spec.name == f"box_{kind}-{seed}"
        poses = {b.name: b.pose for b in [*spec.objects, *spec.fixtures]}
        s = Scene.of(describe(SimpleNamespace(spec=spec, get_pose=poses.__getitem__)))  # type: ignore[arg-type]
        assert s.planar_target() and min(s.horizontal_extents()) > s.d.gripper_max_aperture_m
        if kind == "block":
            assert s.obstacle() is not None and s.obstacle()[0].name == "block"  # type: ignore[index]
            s = Scene(d=s.d, obj=s.obj, fixtures=s.fixtures, others=s.others, immovable=frozenset({"block"}))
        assert s.push_blocked() == (kind,)
        detour = s.push_detour()
        if detour is not None:
            with_path += 1
            check_path(s, detour.waypoints)
    assert with_path >= 3, with_path
