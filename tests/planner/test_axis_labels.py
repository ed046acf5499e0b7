"""The offline planner reads geometry, not axis labels: the same scene with an object described in another body frame
(its axes permuted, the target turned with it) gives the same facts, plans and reflections.

Before, the rules read ``upright`` (body z up) and ``size_m[2]`` as the height: a box described with body y up was
"tilted", its horizontal extents its two smallest sides, a Book needed no tip and a card was not thin.
"""

from __future__ import annotations

import math

import pytest

from adaptpnp.benchmarks import get
from adaptpnp.benchmarks.common import relabel_axes
from adaptpnp.contracts import ErrorCode, ErrorInfo, PlanRequest, ReflectRequest, SceneSpec
from adaptpnp.geometry import quat_angle, quat_from_axis_angle, quat_multiply
from adaptpnp.sim.render import describe
from adaptpnp.sim.world import World
from services.planner.offline.footprints import planar_box, resting_extents, resting_height, up_axis
from services.planner.offline.reflector import reflect
from services.planner.offline.scene_facts import Scene
from services.planner.offline.task_planner import plan
from tests.planner.planner_factories import failed, observation

#: New body axes onto old: body x up, body y up, and a quarter turn about z (x and y swapped).
RELABELS = {
    "x up": quat_from_axis_angle((0.0, 1.0, 0.0), -math.pi / 2),
    "y up": quat_from_axis_angle((1.0, 0.0, 0.0), math.pi / 2),
    "z turned": quat_from_axis_angle((0.0, 0.0, 1.0), math.pi / 2),
}
TASKS = ("box", "book", "edge", "wall", "slope", "slot", "tool_hook", "tool_pusher")
FACTS = (
    "needs_tip",
    "flat_and_thin",
    "horizontal_extents",
    "horizontal_height",
    "fits_gripper_at_target",
    "at_target_level",
    "planar_target",
    "needs_tip_onto_pad",
    "same_face_as_target",
    "target_on_surface",
)


def relabelled(spec: SceneSpec, name: str, rotation: tuple[float, float, float, float]) -> SceneSpec:
    """``spec`` with object ``name`` (and a tool too: every movable object) described in a turned body frame."""
    data = spec.model_dump()
    data["objects"] = [relabel_axes(o, rotation).model_dump() for o in spec.objects]
    if spec.target.pose is not None:
        data["target"]["pose"]["orientation"] = quat_multiply(spec.target.pose.orientation, rotation)
    return SceneSpec.model_validate(data)


def described(spec: SceneSpec):  # type: ignore[no-untyped-def]
    with World(spec) as world:  # no settling: both scenes exactly as specified
        return describe(world)


def rounded(value: object) -> object:
    if isinstance(value, float):
        return round(value, 9)
    if isinstance(value, tuple):
        return tuple(rounded(v) for v in value)
    return value


@pytest.mark.parametrize("relabel", sorted(RELABELS))
@pytest.mark.parametrize("task", TASKS)
def test_the_scene_facts_do_not_depend_on_the_axis_labels(task: str, relabel: str) -> None:
    spec = get(task).make_scene(2000)
    other = relabelled(spec, spec.target.object, RELABELS[relabel])
    a, b = Scene.of(described(spec)), Scene.of(described(other))
    for fact in FACTS:
        assert rounded(getattr(b, fact)()) == rounded(getattr(a, fact)()), fact
    tool_a, tool_b = a.tool(), b.tool()
    assert (tool_a and tool_a.name) == (tool_b and tool_b.name)
    for body_a in a.d.bodies:
        if body_a.role != "object":
            continue
        body_b = next(x for x in b.d.bodies if x.name == body_a.name)
        assert resting_height(body_b) == pytest.approx(resting_height(body_a), abs=1e-9)
        assert resting_extents(body_b) == pytest.approx(resting_extents(body_a), abs=1e-9)
        assert quat_angle(body_b.orientation, body_a.orientation) > 1.5  # the labels did change
        assert body_b.size_m[up_axis(body_b)] == pytest.approx(body_a.size_m[up_axis(body_a)], abs=1e-9)
        hx_a, hy_a, _ = planar_box(body_a)
        hx_b, hy_b, _ = planar_box(body_b)
        assert sorted((hx_b, hy_b)) == pytest.approx(sorted((hx_a, hy_a)), abs=1e-9)


@pytest.mark.parametrize("relabel", sorted(RELABELS))
@pytest.mark.parametrize("task", ("box", "book", "edge", "wall"))
def test_plans_and_reflections_do_not_depend_on_the_axis_labels(task: str, relabel: str) -> None:
    """The first plan, the reflection on its failure and the replan are the same (the reasoning's numbers aside)."""
    spec = get(task).make_scene(2001)
    other = relabelled(spec, spec.target.object, RELABELS[relabel])
    for failure in (ErrorCode.no_grasp_found, ErrorCode.push_stalled):
        outcomes = []
        for scene in (spec, other):
            obs = observation(described(scene))
            first = plan(PlanRequest(instruction="do the task", observation=obs)).plan
            error = ErrorInfo(code=failure, message="scripted")
            reflection = reflect(
                ReflectRequest(instruction="do the task", observation=obs, plan=first, failed_step=0, error=error)
            ).reflection
            history = [failed(first, 0, failure)]
            second = plan(PlanRequest(instruction="do the task", observation=obs, history=history)).plan
            outcomes.append(([s.label() for s in first.steps], reflection.advice, [s.label() for s in second.steps]))
        assert outcomes[1] == outcomes[0], failure
