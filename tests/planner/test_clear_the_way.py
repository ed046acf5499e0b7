"""Moving something out of the way first (issue 12): another object across the way to the target, or beside the
object where the fingers go down, is pushed aside to a free spot in reach, then the task goes on."""

from __future__ import annotations

import math

import numpy as np
import pytest
from planner_factories import box_description, failed, plan_request

from adaptpnp.contracts import ErrorCode, ObjectDescription, PlanSkeleton, Pose
from adaptpnp.geometry import quat_from_yaw
from services.planner.base import PlannerError
from services.planner.offline import reach
from services.planner.offline.backend import OfflineBackend
from services.planner.offline.footprints import footprint_distance, in_footprint
from services.planner.offline.grounding import ASIDE_CLEARANCE_M, aside_region
from services.planner.offline.scene_facts import Scene

backend = OfflineBackend()


def labels(plan: PlanSkeleton) -> list[str]:
    return [s.label() for s in plan.steps]


def blocked_scene(seed: int, *, where: str = "way", size=(0.16, 0.05, 0.06)):  # type: ignore[no-untyped-def]
    """The object (graspable, 5 cm across), its target on the table, and a 10 x 10 x 8 cm block: on the line to
    the target (``where="way"``, seeded along it) or 1-2 cm beside the object (``"beside"``)."""
    rng = np.random.default_rng([seed, 4])
    d = box_description()
    ox, oy = float(rng.uniform(0.35, 0.45)), float(rng.uniform(0.15, 0.3))
    tx, ty = float(rng.uniform(0.5, 0.62)), float(rng.uniform(-0.3, -0.15))
    yaw = math.degrees(math.atan2(ty - oy, tx - ox)) + 90.0  # the object's long side across the way
    if where == "way":
        t = float(rng.uniform(0.4, 0.6))
        bx, by = ox + t * (tx - ox), oy + t * (ty - oy)
    else:
        gap = float(rng.uniform(0.01, 0.02))
        ang = math.radians(yaw)  # along the object's long axis, off its short face
        bx, by = ox + (0.08 + gap + 0.05) * math.cos(ang), oy + (0.08 + gap + 0.05) * math.sin(ang)
    bodies = [
        b.model_copy(update={"size_m": size, "position": (ox, oy, size[2] / 2), "yaw_deg": yaw})
        if b.name == "box"
        else b
        for b in d.bodies
    ]
    block = ObjectDescription(
        name="block", role="object", shape="box", size_m=(0.1, 0.1, 0.08), position=(bx, by, 0.04), yaw_deg=0.0,
        upright=True,
    )  # fmt: skip
    target = Pose(position=(tx, ty, size[2] / 2), orientation=quat_from_yaw(math.radians(yaw)))
    return d.model_copy(update={"bodies": [*bodies, block], "target_pose": target})


def check_aside(d) -> None:  # type: ignore[no-untyped-def]
    s = Scene.of(d)
    region = aside_region(s.with_object("block"))
    ax, ay, _ = region.anchor
    assert reach.within_reach(d, ax, ay)
    x0, x1, y0, y1 = d.table_bounds
    assert x0 <= ax <= x1 and y0 <= ay <= y1
    box = next(b for b in d.bodies if b.name == "box")
    # the block's footprint circle at the spot stays clear of the object
    assert not in_footprint(box, ax, ay) and footprint_distance(box, ax, ay) >= math.hypot(0.1, 0.1) / 2
    # and the spot is out of the way: moved there, the block no longer blocks
    moved = [b.model_copy(update={"position": (ax, ay, 0.04)}) if b.name == "block" else b for b in d.bodies]
    assert Scene.of(d.model_copy(update={"bodies": moved})).obstacle() is None, region.reasoning


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("where", ["way", "beside"])
def test_an_object_in_the_way_is_pushed_aside_first_then_the_object_is_picked(seed: int, where: str) -> None:
    d = blocked_scene(seed, where=where)
    blocking = Scene.of(d).obstacle()
    assert blocking is not None and blocking[0].name == "block"
    plan = backend.plan(plan_request(description=d)).plan
    assert labels(plan) == [
        "push(block, place=aside)",
        "grasp(box)",
        "moveto(box, place=target)",
        "release()",
    ]
    assert "out of the way first" in plan.reasoning
    check_aside(d)


def test_a_box_too_wide_to_grasp_has_its_way_cleared_then_is_pushed() -> None:
    d = blocked_scene(0, size=(0.18, 0.12, 0.09))
    plan = backend.plan(plan_request(description=d)).plan
    assert labels(plan) == ["push(block, place=aside)", "push(box, place=target)"]
    # a push that stalled against it later clears the way too
    d2 = blocked_scene(1, size=(0.18, 0.12, 0.09))
    first = backend.plan(plan_request(description=d2)).plan
    assert labels(first)[0] == "push(block, place=aside)"


def test_a_clear_way_keeps_the_simplest_plan_and_no_free_spot_is_refused() -> None:
    d = box_description()
    assert Scene.of(d).obstacle() is None
    assert labels(backend.plan(plan_request(description=d)).plan)[0] == "grasp(box)"
    # the block boxed in by fixtures on every side: nowhere to push it
    blocked = blocked_scene(2)
    block = next(b for b in blocked.bodies if b.name == "block")
    walls = [
        ObjectDescription(
            name=f"wall{i}",
            role="fixture",
            shape="box",
            size_m=(0.8, 0.8, 0.05),
            position=(block.position[0] + 0.47 * math.cos(a), block.position[1] + 0.47 * math.sin(a), 0.025),
            yaw_deg=0.0,
            upright=True,
        )
        for i, a in enumerate((0.0, math.pi / 2, math.pi, 3 * math.pi / 2))
    ]
    boxed = blocked.model_copy(update={"bodies": [*blocked.bodies, *walls]})
    with pytest.raises(PlannerError) as err:
        aside_region(Scene.of(boxed).with_object("block"))
    assert "no free spot" in err.value.message
    plan = backend.plan(plan_request(description=boxed)).plan
    assert labels(plan)[0] != "push(block, place=aside)"
    replan = backend.plan(plan_request([failed(plan, 0, ErrorCode.collision)], boxed)).plan
    assert "aside" not in " ".join(labels(replan))


def test_the_clearance_is_positive() -> None:
    assert ASIDE_CLEARANCE_M > 0
