"""Tools' working geometry, shared by the executor's tool skill (which strokes with them) and the twin (which
samples where the tool stands at a tool step's sub-goal).

A tool is a movable object whose longest box part is a shaft (the handle), whichever body axis it lies along:
its geometry is worked out in the **tool frame** (:func:`tool_frame`): x along the shaft toward the working end,
z the side that is up as the tool lies (the tool's thinnest extent across the shaft when no pose is given), y
completing the frame. The handle is grasped top-down :data:`GRASP_FROM_END_M` from its -x end, or nearer its
centre of mass for a long or heavy tool (:func:`grip_from_end`). A head box at the +x end reaching to one side
makes an L **hook** (it pulls along -x with the head's inner face, the object in the pocket between head and
shaft); a symmetric head (a T) or none makes a **pusher** (it pushes along +x with the end face). Poses of the
tool frame and of the body convert with :func:`tool_pose_of` and :func:`body_pose_of`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from adaptpnp.contracts.scene import BoxPart, ObjectSpec
from adaptpnp.geometry import box_corners, matrix_to_quat, pose_multiply, quat_conjugate, quat_multiply, quat_to_matrix

Quat = tuple[float, float, float, float]
Transform = tuple[tuple[float, float, float], Quat]

#: The tool is grasped at least this far from its handle's end, metres.
GRASP_FROM_END_M = 0.05
#: Gravity torque about the grip a top-down grasp holds without the tool turning in the fingers, N m: the
#: benchmark hook's (0.1 kg, its centre of mass 0.18 m beyond the grip). A longer or heavier tool is grasped
#: nearer its centre of mass so that its lever stays within this (a 1.5x hook gripped 5 cm from its end slipped).
HOLD_TORQUE_NM = 0.1 * 9.81 * 0.18
#: The working face lies at most this far beyond the grip (the benchmark hook's 0.41 m): a longer tool is gripped
#: nearer its working end, since the hand works a tool near the table only 0.3-0.74 m from the arm's base.
TOOL_REACH_M = 0.41
#: A hook's shaft passes the object's side with this gap, metres (the tool skill's ``lateral_clearance_m``).
LATERAL_CLEARANCE_M = 0.015
#: Pre-contact gap between a tool's working face and the object before a stroke, metres.
STROKE_GAP_M = 0.03
#: The tool's bottom stays this far above the table while it strokes, metres.
TOOL_LIFT_M = 0.004


@dataclass(frozen=True)
class ToolGeometry:
    """Where a tool is held and which face does the work, in the tool frame (x: handle end -> working end; z up)."""

    kind: str  # "hook" (pulls along -x with the head's inner face) or "pusher" (pushes along +x with the end face)
    grasp: tuple[float, float]  # grasp point (x, y)
    handle_width: float  # width of the handle across x, metres
    face_x: float  # x of the working face
    lane_y: tuple[float, float]  # y span of the working face
    shaft_inner_y: float  # hook: y of the shaft's side facing the pocket (else the shaft's centre line)
    side: float  # hook: +1 when the head reaches +y from the shaft, -1 for -y; pusher: 0
    height: float  # thickness of the tool along z
    frame: Quat = (0.0, 0.0, 0.0, 1.0)  # the tool frame's orientation in the body frame (:func:`tool_frame`)


def _part_bounds(part: BoxPart) -> tuple[np.ndarray, np.ndarray]:
    corners = box_corners(part.pose.position, part.pose.orientation, part.size)
    return corners.min(axis=0), corners.max(axis=0)


def tool_frame(spec: ObjectSpec, orientation: Sequence[float] | None = None) -> Quat:
    """The tool frame's orientation in the body frame, from the tool's geometry, not its axis labels.

    x: the long axis of the longest box (the shaft), pointing toward the other boxes (the head) when there are
    any; z: of the shaft's two other axes, the one nearer world up when the body's world ``orientation`` is given
    (pointing up), else the one across which the whole tool is thinnest (ties: the one nearer body z); y = z x x.
    A tool described with its shaft along body x and lying flat, body z up, has the identity frame.
    """
    parts = spec.parts or [BoxPart(size=spec.size)]
    shaft_i = max(range(len(parts)), key=lambda i: max(parts[i].size))
    shaft = parts[shaft_i]
    axes = quat_to_matrix(shaft.pose.orientation)
    k = int(np.argmax(shaft.size))
    x = axes[:, k]
    heads = [pt for i, pt in enumerate(parts) if i != shaft_i]
    if heads:
        centre = np.mean([np.asarray(pt.pose.position) for pt in heads], axis=0)
        if float((centre - np.asarray(shaft.pose.position)) @ x) < 0:
            x = -x
    across = [i for i in range(3) if i != k]
    if orientation is not None:
        world = quat_to_matrix(orientation)
        up_i = max(across, key=lambda i: (abs(float((world @ axes[:, i])[2])), -i))
        z = axes[:, up_i] * (1.0 if float((world @ axes[:, up_i])[2]) >= 0 else -1.0)
    else:
        corners = np.concatenate([box_corners(pt.pose.position, pt.pose.orientation, pt.size) for pt in parts])
        spans = {i: float(np.ptp(corners @ axes[:, i])) for i in across}
        up_i = min(across, key=lambda i: (round(spans[i], 6), -abs(float(axes[2, i]))))
        z = axes[:, up_i] * (1.0 if float(axes[2, up_i]) >= 0 else -1.0)
    m = np.column_stack([x, np.cross(z, x), z])
    if np.allclose(m, np.eye(3), atol=1e-12):
        return (0.0, 0.0, 0.0, 1.0)
    return matrix_to_quat(m)


def tool_pose_of(geometry: ToolGeometry, body_pose: Transform) -> Transform:
    """The world pose of the tool frame of a tool whose body is at ``body_pose``."""
    return pose_multiply(body_pose, ((0.0, 0.0, 0.0), geometry.frame))  # type: ignore[return-value]


def body_pose_of(geometry: ToolGeometry, tool_pose: Transform) -> Transform:
    """The world pose of the body whose tool frame is at ``tool_pose``."""
    return pose_multiply(tool_pose, ((0.0, 0.0, 0.0), quat_conjugate(geometry.frame)))  # type: ignore[return-value]


def _in_tool_frame(part: BoxPart, frame: Quat) -> BoxPart:
    """A part posed in the tool frame instead of the body frame (the same box)."""
    if frame == (0.0, 0.0, 0.0, 1.0):
        return part
    inverse = quat_conjugate(frame)
    position = quat_to_matrix(inverse) @ np.asarray(part.pose.position, dtype=float)
    orientation = quat_multiply(inverse, part.pose.orientation)
    return part.model_copy(
        update={
            "pose": part.pose.model_copy(
                update={"position": tuple(float(v) for v in position), "orientation": orientation}
            )
        }
    )


def grip_from_end(spec: ObjectSpec, handle_end_x: float, face_x: float, least_m: float = GRASP_FROM_END_M) -> float:
    """How far from the handle's end (body x ``handle_end_x``) to grasp the tool, metres.

    ``least_m`` from the end (the longest reach), but nearer the working face (body x ``face_x``) when that lies
    more than :data:`TOOL_REACH_M` beyond the grip (the hand would have to work too close to, or too far from,
    the arm's base), and nearer the centre of mass (the body origin: a compound's mass is centred on its bounding
    box) when the tool's weight about the grip would exceed :data:`HOLD_TORQUE_NM`.
    """
    lever = HOLD_TORQUE_NM / (spec.mass * 9.81)
    by_weight = -handle_end_x - lever  # the origin lies -handle_end_x beyond the handle's end
    by_reach = (face_x - handle_end_x) - TOOL_REACH_M
    return float(min(max(least_m, by_weight, by_reach), (face_x - handle_end_x) / 2))


def tool_geometry(
    spec: ObjectSpec, grasp_from_end_m: float = GRASP_FROM_END_M, orientation: Sequence[float] | None = None
) -> ToolGeometry:
    """The tool's working geometry from its spec, in its tool frame (:func:`tool_frame`, with the body's world
    ``orientation`` when known), gripped where :func:`grip_from_end` says (at least ``grasp_from_end_m`` from the
    handle's end); ``ValueError`` saying why the body is no usable tool."""
    frame = tool_frame(spec, orientation)
    geometry, handle_end_x = _working_geometry(spec, grasp_from_end_m, frame)
    from_end = grip_from_end(spec, handle_end_x, geometry.face_x, grasp_from_end_m)
    return replace(geometry, grasp=(handle_end_x + from_end, geometry.grasp[1]), frame=frame)


def _working_geometry(spec: ObjectSpec, grasp_from_end_m: float, frame: Quat) -> tuple[ToolGeometry, float]:
    """The geometry (in the tool frame ``frame``) gripped ``grasp_from_end_m`` from the handle's end, and the x of
    that end."""
    parts = [_in_tool_frame(pt, frame) for pt in (spec.parts or [BoxPart(size=spec.size)])]
    bounds = [_part_bounds(pt) for pt in parts]
    extents = [hi - lo for lo, hi in bounds]
    shaft_i = max(range(len(parts)), key=lambda i: extents[i][0])
    s_lo, s_hi = bounds[shaft_i]
    if extents[shaft_i][0] < 2.5 * extents[shaft_i][1]:
        raise ValueError(
            f"{spec.name!r} has no shaft: its longest box is {extents[shaft_i][0]:.3f} m long and "
            f"{extents[shaft_i][1]:.3f} m wide; a tool's handle must be at least 2.5 times as long as it is wide"
        )
    width = float(extents[shaft_i][1])
    grasp = (float(s_lo[0] + grasp_from_end_m), float((s_lo[1] + s_hi[1]) / 2))
    heads = [b for i, b in enumerate(bounds) if i != shaft_i]
    height = float(max(hi[2] for _, hi in bounds) - min(lo[2] for lo, _ in bounds))
    shaft_mid = float((s_lo[1] + s_hi[1]) / 2)
    if heads:
        h_lo, h_hi = max(heads, key=lambda b: b[0][0])
        reach_plus = float(h_hi[1] - s_hi[1])
        reach_minus = float(s_lo[1] - h_lo[1])
        one_sided = max(reach_plus, reach_minus) > 0.02 and min(reach_plus, reach_minus) < 0.005
        if one_sided:
            side = 1.0 if reach_plus > reach_minus else -1.0
            inner = float(s_hi[1]) if side > 0 else float(s_lo[1])
            lane = (inner, float(h_hi[1])) if side > 0 else (float(h_lo[1]), inner)
            return ToolGeometry("hook", grasp, width, float(h_lo[0]), lane, inner, side, height), float(s_lo[0])
        pusher = ToolGeometry(
            "pusher",
            grasp,
            width,
            float(max(h_hi[0], s_hi[0])),
            (float(h_lo[1]), float(h_hi[1])),
            shaft_mid,
            0.0,
            height,
        )
        return pusher, float(s_lo[0])
    bare = ToolGeometry(
        "pusher", grasp, width, float(s_hi[0]), (float(s_lo[1]), float(s_hi[1])), shaft_mid, 0.0, height
    )
    return bare, float(s_lo[0])


def tool_origin_behind(
    geometry: ToolGeometry,
    hull: np.ndarray,
    center: Sequence[float],
    direction: Sequence[float],
    gap: float,
    lateral_clearance: float = LATERAL_CLEARANCE_M,
) -> tuple[np.ndarray, float]:
    """Planar position and heading of the tool's origin with its working face ``gap`` behind an object (outline
    ``hull``, (N, 2) world points, centre ``center``) along the unit ``direction`` it is to move: a pusher's face
    across the line through the centre, a hook's shaft beside the object with ``lateral_clearance``. The tool
    skill's strokes start here (``services.executor.skills.tool.plan_stroke``), so twin and executor agree."""
    u = np.asarray(direction, dtype=float)
    u = u / np.linalg.norm(u)
    hull = np.asarray(hull, dtype=float)
    sigma = 1.0 if geometry.kind == "pusher" else -1.0  # tool forward (+x) along u for a pusher, against it for a hook
    f = sigma * u
    yv = np.array([-f[1], f[0]])  # tool +y in the world
    back = float(np.min(hull @ u))  # the object's rearmost extent along u
    along = back - gap - sigma * geometry.face_x
    if geometry.kind == "hook":
        t = hull @ yv
        if geometry.side > 0:
            across = float(t.min()) - lateral_clearance - geometry.shaft_inner_y
        else:
            across = float(t.max()) + lateral_clearance - geometry.shaft_inner_y
    else:
        lane_mid = (geometry.lane_y[0] + geometry.lane_y[1]) / 2
        across = float(np.asarray(center, dtype=float)[:2] @ yv) - lane_mid
    return u * along + yv * across, math.atan2(float(f[1]), float(f[0]))


__all__ = [
    "GRASP_FROM_END_M",
    "HOLD_TORQUE_NM",
    "LATERAL_CLEARANCE_M",
    "STROKE_GAP_M",
    "TOOL_LIFT_M",
    "TOOL_REACH_M",
    "ToolGeometry",
    "grip_from_end",
    "tool_geometry",
    "tool_origin_behind",
]
