"""The tool's pose at the sub-goal of a tool step (services/twin/tools.py)."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from adaptpnp.benchmarks import get
from adaptpnp.contracts import PlanStep, SampleRequest
from adaptpnp.geometry import yaw_of
from services.twin.pipeline import sample
from services.twin.world_cache import WorldCache


@pytest.mark.parametrize(("task", "tool"), [("tool_hook", "hook"), ("tool_pusher", "pusher")])
def test_tool_steps_sample_the_tool_pose(task: str, tool: str) -> None:
    """A tool step's candidates carry the tool's settled pose: lying flat behind the object along the push, in
    contact range but not in it, the hand on its handle reachable; the same run after run."""
    spec = get(task).make_scene(2)
    assert spec.target.region is not None
    req = SampleRequest(
        scene=spec,
        step=PlanStep(primitive="push", object="block", params={"place": "target", "tool": tool}),
        anchor=spec.target.region.center,
        n_candidates=32,
        chunk_size=16,
        render=False,
        seed=4,
    )
    cache = WorldCache()
    result = sample(req, cache=cache)
    block0 = np.asarray(spec.object("block").pose.position[:2])
    for c in result.candidates:
        assert c.tool_pose is not None and c.scores["tool"] == 1.0 and c.scores["ik"] == 1.0
        u = np.asarray(c.pose.position[:2]) - block0
        u /= np.linalg.norm(u)
        heading = np.array([math.cos(yaw_of(c.tool_pose.orientation)), math.sin(yaw_of(c.tool_pose.orientation))])
        sigma = 1.0 if tool == "pusher" else -1.0  # a pusher points along the push, a hook against the pull
        assert float(heading @ (sigma * u)) > math.cos(math.radians(5.0))
        assert abs(c.tool_pose.position[2] - spec.object(tool).pose.position[2]) < 0.002  # flat on the table
        # a pusher's origin lies behind the object (its pad at the back), a hook's ahead (its head at the back)
        along = float((np.asarray(c.tool_pose.position[:2]) - np.asarray(c.pose.position[:2])) @ u)
        assert sigma * along < 0.0
        world = cache.get(spec)
        poses = {o.name: o.pose.as_tuple() for o in spec.objects}
        world.place_all({**poses, "block": c.pose.as_tuple(), tool: c.tool_pose.as_tuple()})
        assert world.penetration(tool) < 0.002  # not in the object, the table or anything else
        gap = p.getClosestPoints(
            world.object_ids[tool], world.object_ids["block"], distance=0.05, physicsClientId=world.client
        )
        assert gap and min(pt[8] for pt in gap) < 0.02  # the working face just behind the object
    again = sample(req, cache=WorldCache())
    assert [c.tool_pose for c in again.candidates] == [c.tool_pose for c in result.candidates]
    cache.clear()


@pytest.mark.parametrize("task", ["tool_hook", "tool_pusher"])
def test_the_twin_places_the_tool_where_the_tool_skill_starts_its_stroke(task: str) -> None:
    """The tool skill's stroke starts where the twin places the tool (both use adaptpnp.tools.tool_origin_behind)."""
    from adaptpnp.tools import tool_geometry, tool_origin_behind
    from services.executor.skills.planar import footprint
    from services.executor.skills.tool import ToolConfig, plan_stroke

    spec = get(task).make_scene(1)
    tool = "hook" if task == "tool_hook" else "pusher"
    geometry = tool_geometry(spec.object(tool))
    block = spec.object("block")
    cfg = ToolConfig()
    hull = footprint(block, block.pose)
    center = np.asarray(block.pose.position[:2])
    for angle in np.linspace(-math.pi, math.pi, 9):
        u = np.array([math.cos(angle), math.sin(angle)])
        stroke = plan_stroke(geometry, hull, center, center + u, 0.05, cfg)
        xy, yaw = tool_origin_behind(geometry, hull, center, u, cfg.gap_m, cfg.lateral_clearance_m)
        assert np.allclose(xy, stroke.start, atol=1e-9) and yaw == pytest.approx(stroke.yaw)
