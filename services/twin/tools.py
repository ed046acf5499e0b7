"""Tool steps: where the tool stands at the sub-goal, sampled and settled with the object's candidate pose.

A tool step is a ``push`` with ``params["tool"]`` (``push(block, place="target", tool="hook")``). The object's
candidate poses are sampled and settled like any push (:func:`services.twin.se2_sampler.generate_se2`); for the
candidates the ranking checks (:func:`services.twin.ranking.check_reach`), the tool's pose at the sub-goal is
sampled too (:func:`place_tool`): the end of the tool skill's last stroke, the working face just behind the
object at the candidate along the push (``candidate - current``; a hook's shaft beside it, a pusher's face across
the line through its centre: :func:`adaptpnp.tools.tool_origin_behind`), lying flat on the table. It is placed
with each gap of :data:`TOOL_GAPS_M` in turn, in the twin world with the object at the candidate and the others
where they are, settled, and kept when it is feasible (not interpenetrating, not off the table, at rest, not
disturbing the object or anything else: the same filter as a candidate's). The settled tool pose travels in
``Candidate.tool_pose``.

The hand poses checked for reachability (:func:`tool_hand_poses`): the hand on the handle's grasp point, top-down
across the shaft as the tool skill grasps it, with the tool at its sub-goal pose lifted :data:`TOOL_LIFT_M`, and
with the tool :data:`STROKE_GAP_M` further back (the last stroke's pre-contact pose).
"""

from __future__ import annotations

import numpy as np

from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.plan import Primitive
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import box_corners, pose_multiply, with_heading, yaw_of
from adaptpnp.panda import FINGERTIP_BELOW_TCP_M, top_down_orientation
from adaptpnp.tools import (
    STROKE_GAP_M,
    TOOL_LIFT_M,
    ToolGeometry,
    body_pose_of,
    tool_geometry,
    tool_origin_behind,
    tool_pose_of,
)
from services.twin.candidates import resting_offset
from services.twin.reach import HandPose, push_direction
from services.twin.scene import current_poses
from services.twin.types import Placement
from services.twin.world_cache import WORLDS, WorldCache

#: Gaps between the tool's working face and the object tried in turn, metres.
TOOL_GAPS_M = (0.005, 0.015)
#: The fingertips close this far above the tool's bottom (the tool skill's grasp height).
GRIP_ABOVE_BOTTOM_M = 0.0065


def tool_of(request: SampleRequest) -> str | None:
    """The tool a push step names (``params["tool"]``), or None."""
    if request.step.primitive is not Primitive.push:
        return None
    tool = request.step.params.get("tool")
    return str(tool) if tool else None


def _geometry(request: SampleRequest, tool: str) -> ToolGeometry | None:
    names = [o.name for o in request.scene.objects]
    if tool not in names or tool == request.step.object:
        return None
    try:
        return tool_geometry(request.scene.object(tool), orientation=current_poses(request)[tool].orientation)
    except ValueError:
        return None


def place_tool(
    request: SampleRequest, sample_id: int, pose: Pose, *, cache: WorldCache | None = None
) -> tuple[Pose | None, str]:
    """The tool's settled pose at the sub-goal of a candidate whose object pose is ``pose``, or None and why."""
    tool = tool_of(request)
    assert tool is not None and request.step.object is not None
    geometry = _geometry(request, tool)
    if geometry is None:
        return None, f"{tool!r} is no usable tool"
    obj = request.scene.object(request.step.object)
    tool_spec = request.scene.object(tool)
    current = current_poses(request)
    u = push_direction(request.scene, current[obj.name], pose)
    hull = box_corners(pose.position, pose.orientation, obj.size)[:, :2]
    poses = dict(current)
    poses[obj.name] = pose
    world = (cache if cache is not None else WORLDS).get(request.scene)
    reasons = []
    for gap in TOOL_GAPS_M:
        xy, yaw = tool_origin_behind(geometry, hull, pose.position, u, gap)
        # the tool frame turned to the stroke's heading, as it lies now; the body's orientation follows from it
        frame_now = tool_pose_of(geometry, current[tool].as_tuple())[1]
        orn = body_pose_of(geometry, ((0.0, 0.0, 0.0), with_heading(frame_now, yaw)))[1]
        z = request.scene.table.height + resting_offset(tool_spec, orn)
        placement = Placement(sample_id, (float(xy[0]), float(xy[1]), float(z)), orn)
        with world.lock:
            outcome = world.evaluate(tool, placement, poses)
        if outcome.feasible and outcome.pose is not None:
            return outcome.pose, ""
        reasons.append(f"{outcome.reason} at {gap * 1000:.0f} mm")
    return None, ", ".join(reasons)


def tool_hand_poses(request: SampleRequest, tool_pose: Pose, pose: Pose) -> list[HandPose]:
    """The hand poses holding the tool at its sub-goal pose and at the last stroke's pre-contact pose."""
    tool = tool_of(request)
    assert tool is not None and request.step.object is not None
    geometry = _geometry(request, tool)
    assert geometry is not None
    spec = request.scene.object(tool)
    current = current_poses(request)[request.step.object]
    u = push_direction(request.scene, current, pose)
    bottom = float(box_corners(tool_pose.position, tool_pose.orientation, spec.size)[:, 2].min())
    z = bottom + TOOL_LIFT_M + GRIP_ABOVE_BOTTOM_M + FINGERTIP_BELOW_TCP_M
    frame = tool_pose_of(geometry, tool_pose.as_tuple())
    orn = (top_down_orientation(yaw_of(frame[1])),)
    grip, _ = pose_multiply(frame, ((geometry.grasp[0], geometry.grasp[1], 0.0), (0, 0, 0, 1)))
    out = []
    for label, back in (("tool at the sub-goal", 0.0), ("tool stroke pre-contact", STROKE_GAP_M)):
        xy = np.asarray(grip[:2], dtype=float) - back * u
        out.append(HandPose(label, (float(xy[0]), float(xy[1]), float(z)), orn))
    return out


__all__ = ["STROKE_GAP_M", "TOOL_GAPS_M", "place_tool", "tool_hand_poses", "tool_of"]
