"""Tool use: grasp a tool, then push or pull an object with the tool's working face as the effector.

A tool step is the ``push`` primitive with ``params["tool"] = "<tool name>"``:
``push(block, place="target", tool="hook")``. The skill

1. **grasps the tool** when the gripper does not hold it yet: a top-down grasp across its square
   handle where its geometry puts the grip (``adaptpnp.tools.grip_from_end``: near the handle's end, nearer
   the middle for a long or heavy tool; the handle must be narrower than the aperture), lifted and checked;
   the hand-to-tool transform measured after the lift is what every later motion is planned with;
2. **strokes**, closed loop on the object's observed pose: each stroke drives the object along
   ``v = target - object`` (planar), with the tool's working face placed a few centimetres behind
   the object (on the side away from the target), lowered there from above, moved through the
   object by a PID law on the remaining distance at no more than 0.15 m/s, backed off and lifted.
   Every stroke is re-planned from the pose the previous one left;
   A tool that slips in the hand (its measured pose drifts from the hold recorded at the grasp) or drops out
   of it is set down and grasped again (``max_regrasps`` times) before the skill reports ``slipped``;
3. stops when the object's centre is within the request's position tolerance of the sub-goal
   (planar; a tool controls the object's position, not its heading), and rests the tool on the
   table, still held, so a following ``release`` just opens the fingers.

Tool geometry comes from the tool's spec and how it lies (:func:`tool_geometry`, in the tool frame of
:func:`adaptpnp.tools.tool_frame`): the longest box is the shaft, whichever body axis it lies along; a
head box at its working end reaching to one side makes an L **hook** (it pulls with the head's inner
face, the object in the pocket between head and shaft); a symmetric head (a T) or none makes a
**pusher** (it pushes with the end face).

Failures (closed set): ``push_stalled`` (strokes stopped making progress, or the object is
jammed: the tool met a force far above what sliding it takes), ``slipped`` (the tool dropped out
of the fingers or turned or shifted in the hand), ``out_of_reach`` / ``ik_failure`` (the hand
cannot take the tool where the stroke needs it), ``object_fell``, ``timeout`` (simulated-time
budget), ``not_grasped`` (the grasp of the tool closed on nothing, or the gripper holds something
else), ``no_grasp_found`` (the handle is too wide), ``invalid_request`` (the named tool is not a
movable object, or is the object itself). What a failed stroke did stays done.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.scene import BoxPart, ObjectSpec
from adaptpnp.geometry import (
    box_corners,
    pose_invert,
    pose_multiply,
    quat_angle,
    quat_from_yaw,
    quat_to_matrix,
    wrap_angle,
    yaw_of,
)
from adaptpnp.sim.world import World
from adaptpnp.tools import (
    GRASP_FROM_END_M,
    LATERAL_CLEARANCE_M,
    STROKE_GAP_M,
    TOOL_LIFT_M,
    ToolGeometry,
    body_pose_of,
    tool_geometry,
    tool_origin_behind,
    tool_pose_of,
)
from services.executor.arm import (
    FINGERTIP_BELOW_TCP_M,
    MAX_APERTURE_M,
    TABLE_CLEARANCE_M,
    VERTICAL_SPEED,
    Arm,
    MotionError,
    top_down_orientation,
)
from services.executor.skills.base import SkillResult, fell_message, lowest_point_z, position_error
from services.executor.skills.planar import footprint
from services.executor.skills.push import _PID, MAX_PUSH_SPEED

#: Tools are held with at least this grip, newtons (the feasibility study: 10 N or more).
MIN_TOOL_GRIP_N = 10.0
#: Horizontal distance from the base beyond which the hand, pointing down near the table, has no IK (measured).
TOOL_HAND_REACH_M = 0.74


@dataclass(frozen=True)
class ToolConfig:
    """Tuning of the tool skill."""

    speed: float = 0.1  # m/s while the tool is in contact, at most MAX_PUSH_SPEED
    gap_m: float = STROKE_GAP_M  # pre-contact gap between the working face and the object
    lateral_clearance_m: float = LATERAL_CLEARANCE_M  # hook: gap between the shaft and the object's side
    min_stroke_m: float = 0.005
    max_stroke_m: float = 0.10
    kp: float = 0.9
    ki: float = 0.05
    kd: float = 0.05
    tool_lift_m: float = TOOL_LIFT_M  # tool bottom above the table while stroking
    safe_above_m: float = 0.04  # tool bottom above the tallest object in transit
    grasp_from_end_m: float = GRASP_FROM_END_M  # grasp point's distance from the handle's end
    stall_strokes: int = 6  # strokes without a new best distance before push_stalled
    stall_progress: float = 0.03
    max_strokes: int = 40
    settle_s: float = 0.15
    slip_position_m: float = 0.015  # tool shifted more than this in the hand: slipped
    slip_angle_deg: float = 8.0  # or turned more than this
    blocking_force_factor: float = 8.0
    min_blocking_force_n: float = 20.0
    axis_deviations_deg: tuple[float, ...] = (45.0, 25.0, 10.0)  # fallback strokes, ever closer to the radial axis
    max_regrasps: int = 2  # a tool that slipped in (or out of) the hand is set down and grasped again this often

    def __post_init__(self) -> None:
        if not 0 < self.speed <= MAX_PUSH_SPEED:
            raise ValueError(f"tool speed {self.speed} m/s must be in (0, {MAX_PUSH_SPEED}]")


Transform = tuple[tuple[float, float, float], tuple[float, float, float, float]]


@dataclass
class Held:
    """The tool in the hand: its geometry and the tool pose in the tool-centre-point frame, as measured."""

    name: str
    geometry: ToolGeometry
    in_hand: Transform  # tool pose in the TCP frame
    bottom_below_tcp: float  # how far the tool's lowest point hangs below the TCP


def _tool_pose(world: World, name: str) -> Transform:
    return world.get_pose(name).as_tuple()


def _tool_bottom(spec: ObjectSpec, pose: Transform) -> float:
    parts = spec.parts or [BoxPart(size=spec.size)]
    lows = []
    for pt in parts:
        pos, orn = pose_multiply(pose, pt.pose.as_tuple())
        lows.append(float(box_corners(pos, orn, pt.size)[:, 2].min()))
    return min(lows)


def _measure_hold(world: World, arm: Arm, name: str, geometry: ToolGeometry) -> Held:
    tcp, orn = arm.tcp_pose()
    tcp_t = (tuple(float(v) for v in tcp), tuple(orn))
    tool_t = _tool_pose(world, name)
    rel = pose_multiply(pose_invert(tcp_t), tool_t)
    bottom = float(tcp[2]) - _tool_bottom(world.object_spec(name), tool_t)
    return Held(name, geometry, rel, bottom)  # type: ignore[arg-type]


def _reference_hold(world: World, arm: Arm, name: str, geometry: ToolGeometry) -> Held:
    """The hold recorded when the tool was grasped (``arm.held_in_hand``), else the hold as measured now."""
    in_hand = getattr(arm, "held_in_hand", None)
    if in_hand is None:
        return _measure_hold(world, arm, name, geometry)
    tcp, orn = arm.tcp_pose()
    tool_t = pose_multiply((tuple(float(v) for v in tcp), tuple(orn)), in_hand)
    bottom = float(tcp[2]) - _tool_bottom(world.object_spec(name), tool_t)  # type: ignore[arg-type]
    return Held(name, geometry, in_hand, bottom)


def _hold_drift(world: World, arm: Arm, held: Held) -> tuple[float, float]:
    """How far (m) and by what angle (deg) the tool moved in the hand since it was grasped."""
    now = _measure_hold(world, arm, held.name, held.geometry).in_hand
    d = float(np.linalg.norm(np.asarray(now[0]) - np.asarray(held.in_hand[0])))
    return d, math.degrees(quat_angle(now[1], held.in_hand[1]))


def tcp_for_tool(held: Held, xy: np.ndarray, yaw: float, bottom_z: float) -> Transform:
    """TCP pose putting the tool flat, its tool frame's origin at planar pose (``xy``, ``yaw``), its lowest point at
    ``bottom_z``."""
    spec_half = held.geometry.height / 2
    tool = ((float(xy[0]), float(xy[1]), bottom_z + spec_half), quat_from_yaw(yaw))
    body = body_pose_of(held.geometry, tool)  # type: ignore[arg-type]
    tcp_pos, tcp_orn = pose_multiply(body, pose_invert(held.in_hand))
    return tcp_pos, tcp_orn  # type: ignore[return-value]


def _fingers_on(arm: Arm, name: str) -> bool:
    left, right = arm.finger_contacts(name)
    return left and right


def grasp_tool(world: World, arm: Arm, name: str, cfg: ToolConfig) -> tuple[Held | None, SkillResult | None]:
    """Top-down grasp across the tool's handle near its end; the hold, or the failure."""
    spec = world.object_spec(name)
    pose = world.get_pose(name)
    try:
        geometry = tool_geometry(spec, cfg.grasp_from_end_m, pose.orientation)
    except ValueError as exc:
        return None, SkillResult.fail(ErrorCode.no_grasp_found, f"cannot use {name!r} as a tool: {exc}")
    if geometry.handle_width > MAX_APERTURE_M - 0.02:
        return None, SkillResult.fail(
            ErrorCode.no_grasp_found,
            f"the handle of {name!r} is {geometry.handle_width * 100:.1f} cm wide; the gripper opens "
            f"{MAX_APERTURE_M * 100:.0f} cm and needs 2 cm of margin",
        )
    if arm.grip_force_n < MIN_TOOL_GRIP_N:
        return None, SkillResult.fail(
            ErrorCode.not_grasped,
            f"the grip of {arm.grip_force_n:.0f} N is below the {MIN_TOOL_GRIP_N:.0f} N a tool needs",
        )
    tool_t = tool_pose_of(geometry, pose.as_tuple())  # type: ignore[arg-type]
    if float(quat_to_matrix(tool_t[1])[2, 2]) < math.cos(math.radians(10)):
        return None, SkillResult.fail(
            ErrorCode.no_grasp_found, f"{name!r} does not lie flat; a tool is grasped from above lying flat"
        )
    grasp_pt, _ = pose_multiply(tool_t, ((geometry.grasp[0], geometry.grasp[1], 0.0), (0.0, 0.0, 0.0, 1.0)))
    tool_yaw = yaw_of(tool_t[1])
    hand_yaw = wrap_angle(tool_yaw)  # closing across the shaft; the working end then points away from the wrist
    orn = top_down_orientation(hand_yaw)
    top = world.spec.table.height
    bottom = lowest_point_z(spec, pose)
    tip_grasp = max(top + TABLE_CLEARANCE_M + 0.0035, bottom + 0.0065)
    tip_safe = _safe_bottom(world, cfg) + 0.02
    z_above = tip_safe + FINGERTIP_BELOW_TCP_M
    z_grasp = tip_grasp + FINGERTIP_BELOW_TCP_M
    start_z = float(pose.position[2])
    gx, gy = float(grasp_pt[0]), float(grasp_pt[1])
    try:
        arm.ensure_ready()
        here, _ = arm.fk(arm._q_cmd)
        if here[2] < z_above - 0.005:
            arm.move_linear((here[0], here[1], z_above), speed=VERTICAL_SPEED)
        arm.open_gripper()
        arm.transit((gx, gy, z_above), orn, min_fingertip_z=tip_safe - 0.01)
        arm.move_linear((gx, gy, z_grasp), orn, speed=0.1)
        aperture = arm.close_gripper(seconds=1.0)
        if aperture < 0.003 or not _fingers_on(arm, name):
            arm.open_gripper()
            arm.move_linear((gx, gy, z_above), orn, speed=VERTICAL_SPEED)
            return None, SkillResult.fail(
                ErrorCode.not_grasped,
                f"the fingers closed to {aperture * 100:.1f} cm without holding the handle of {name!r}",
                actions=1,
            )
        arm.move_linear((gx, gy, z_grasp + 0.04), orn, speed=0.05)
        arm.wait(0.3)
    except MotionError as exc:
        return None, SkillResult.fail(exc.code, f"cannot grasp the tool {name!r}: {exc.message}", actions=1)
    rose = float(world.get_pose(name).position[2]) - start_z
    if not _fingers_on(arm, name) or rose < 0.025:
        return None, SkillResult.fail(
            ErrorCode.slipped,
            f"the tool {name!r} slipped out of the gripper while lifting (it rose {rose * 100:.1f} cm of 4 cm)",
            actions=1,
        )
    arm.holding = name
    held = _measure_hold(world, arm, name, geometry)
    arm.held_in_hand = held.in_hand  # the grasp transform, as the grasp skill records it
    return held, None


def _safe_bottom(world: World, cfg: ToolConfig, exclude: str | None = None) -> float:
    """Tool-bottom height that clears every movable object (but the held tool) by ``safe_above_m``."""
    tops = [world.spec.table.height]
    for o in world.object_names:
        if o == exclude:
            continue
        pose = world.get_pose(o)
        tops.append(2 * float(pose.position[2]) - lowest_point_z(world.object_spec(o), pose))
    return max(tops) + cfg.safe_above_m


@dataclass(frozen=True)
class Stroke:
    """One planned stroke: the tool origin's planar pose before contact and at the end, and its heading."""

    start: np.ndarray
    end: np.ndarray
    yaw: float
    direction: np.ndarray
    length: float


def plan_stroke(
    geometry: ToolGeometry,
    hull: np.ndarray,
    center: np.ndarray,
    target: np.ndarray,
    length: float,
    cfg: ToolConfig,
    direction: np.ndarray | None = None,
) -> Stroke:
    """Place the working face ``gap_m`` behind the object (away from the target) and drive it ``length`` through it.

    The stroke runs along ``target - center``, or along ``direction`` (a unit vector) when given.
    """
    v = target - center if direction is None else np.asarray(direction, dtype=float)
    u = v / np.linalg.norm(v)
    start, heading = tool_origin_behind(geometry, hull, center, u, cfg.gap_m, cfg.lateral_clearance_m)
    end = start + u * (cfg.gap_m + length)
    return Stroke(start, end, heading, u, length)


def stroke_directions(
    geometry: ToolGeometry, center: np.ndarray, target: np.ndarray, base_xy: np.ndarray, cfg: ToolConfig
) -> list[np.ndarray]:
    """Stroke directions to try: straight at the target, then (when that is far off the arm's natural axis) clamped.

    A tool works comfortably along the radial axis through the object: a pusher pushes away from the
    base, a hook pulls towards it, so the hand stays between the base and the tool. A stroke turned
    far from that axis (a small sideways correction, say) may need the hand beyond the arm's reach;
    the fallbacks turn the stroke to within each of ``axis_deviations_deg`` of the axis in turn,
    which still removes part of the sideways error.
    """
    v = target - center
    u = v / max(float(np.linalg.norm(v)), 1e-9)
    radial = center - np.asarray(base_xy, dtype=float)
    axis = radial / max(float(np.linalg.norm(radial)), 1e-9)
    if geometry.kind == "hook":
        axis = -axis
    dev = math.atan2(axis[0] * u[1] - axis[1] * u[0], float(axis @ u))
    out = [u]
    for limit_deg in cfg.axis_deviations_deg:
        limit = math.radians(limit_deg)
        if abs(dev) <= limit:
            continue
        turn = math.copysign(limit, dev)
        c, s_ = math.cos(turn), math.sin(turn)
        out.append(np.array([c * axis[0] - s_ * axis[1], s_ * axis[0] + c * axis[1]]))
    return out


def _blocking_force(world: World, name: str, cfg: ToolConfig) -> float:
    spec = world.object_spec(name)
    mu = spec.friction * world.spec.table.friction
    return max(cfg.min_blocking_force_n, cfg.blocking_force_factor * mu * spec.mass * 9.81)


def _contact_force(world: World, a: str, b: str) -> float:
    return float(sum(c[9] for c in world.contact_points(a, b)))


def execute_stroke(world: World, arm: Arm, held: Held, name: str, stroke: Stroke, cfg: ToolConfig) -> str:
    """Lift, transit above the start, lower the tool, stroke, back off and lift; ``pushed``/``landed``/``blocked``."""
    top = world.spec.table.height
    safe = _safe_bottom(world, cfg, exclude=held.name)
    low = top + cfg.tool_lift_m
    limit = _blocking_force(world, name, cfg)
    over = 0

    def jammed() -> bool:
        nonlocal over
        over = over + 1 if _contact_force(world, held.name, name) > limit else 0
        return over >= 3

    start_hi = tcp_for_tool(held, stroke.start, stroke.yaw, safe)
    start_lo = tcp_for_tool(held, stroke.start, stroke.yaw, low)
    end_lo = tcp_for_tool(held, stroke.end, stroke.yaw, low)
    here, orn = arm.fk(arm._q_cmd)
    lift_z = here[2] + max(0.0, safe - (here[2] - held.bottom_below_tcp))
    if lift_z > here[2] + 0.003:
        arm.move_linear((here[0], here[1], lift_z), orn, speed=VERTICAL_SPEED)
    arm.transit(start_hi[0], start_hi[1], min_fingertip_z=min(lift_z, start_hi[0][2]) - FINGERTIP_BELOW_TCP_M - 0.01)
    arm.move_linear(
        start_lo[0], start_lo[1], speed=VERTICAL_SPEED / 2, abort_if=lambda: bool(world.contact_points(held.name, name))
    )
    if world.contact_points(held.name, name):
        arm.move_linear(start_hi[0], start_hi[1], speed=VERTICAL_SPEED)
        return "landed"
    result = arm.move_linear(end_lo[0], end_lo[1], speed=cfg.speed, abort_if=jammed)
    now, _ = arm.tcp_pose()
    back = np.asarray(now, dtype=float)
    back[:2] -= stroke.direction * 0.005
    arm.move_linear(back, start_lo[1], speed=cfg.speed)
    arm.wait(cfg.settle_s)
    arm.move_linear((back[0], back[1], back[2] + (safe - low)), start_lo[1], speed=VERTICAL_SPEED)
    return "blocked" if result.aborted else "pushed"


def rest_tool(world: World, arm: Arm, held: Held, cfg: ToolConfig) -> None:
    """Lower the held tool straight down until it rests just above the table (a later release drops it gently)."""
    here, orn = arm.fk(arm._q_cmd)
    bottom = here[2] - held.bottom_below_tcp
    target_bottom = world.spec.table.height + 0.002
    if bottom > target_bottom + 0.001:
        arm.move_linear((here[0], here[1], here[2] - (bottom - target_bottom)), orn, speed=VERTICAL_SPEED / 2)
        arm.wait(0.2)


def tool_push(
    world: World,
    arm: Arm,
    name: str,
    subgoal: Pose,
    tool: str,
    *,
    position_tolerance_m: float = 0.015,
    time_budget_s: float = 120.0,
    config: ToolConfig | None = None,
) -> SkillResult:
    """Drive object ``name`` to the sub-goal's planar position with tool ``tool`` (grasped first if not held)."""
    cfg = config or ToolConfig()
    if tool not in world.object_names or tool == name:
        return SkillResult.fail(
            ErrorCode.invalid_request,
            f"tool {tool!r} must be a movable object other than {name!r}; movable objects: "
            f"{', '.join(world.object_names)}",
        )
    if arm.holding not in (None, tool):
        return SkillResult.fail(
            ErrorCode.not_grasped, f"the gripper holds {arm.holding!r}; release it before using the tool {tool!r}"
        )
    start_time = world.sim_time
    log: list[str] = []
    actions = 0
    if arm.holding is None:
        held, failure = grasp_tool(world, arm, tool, cfg)
        actions += 1
        if failure is not None:
            return failure
        assert held is not None
        log.append(f"grasped the tool {tool!r} by its handle with {arm.grip_force_n:.0f} N ({held.geometry.kind})")
    else:
        try:
            geometry = tool_geometry(world.object_spec(tool), cfg.grasp_from_end_m, world.get_pose(tool).orientation)
        except ValueError as exc:
            return SkillResult.fail(ErrorCode.invalid_request, f"cannot use {tool!r} as a tool: {exc}")
        held = _reference_hold(world, arm, tool, geometry)
        log.append(f"using the tool {tool!r} already in the gripper ({geometry.kind})")
    start_pose = world.get_pose(name)
    target = np.asarray(subgoal.position[:2], dtype=float)
    pid = _PID(cfg.kp, cfg.ki, cfg.kd)
    best, since_best, strokes, blocked, gap_extra, regrasps = math.inf, 0, 0, 0, 0.0, 0
    spec = world.object_spec(name)
    while True:
        pose = world.get_pose(name)
        d = position_error(pose, subgoal, planar=True)
        status = f"stroke {strokes}: {d * 100:.1f} cm from the sub-goal"
        if d <= position_tolerance_m:
            log.append(status + " -> there")
            try:
                rest_tool(world, arm, held, cfg)
            except MotionError as exc:
                log.append(f"could not rest the tool on the table: {exc.message}")
            return SkillResult.ok(
                f"{name!r} moved to the sub-goal with the {held.geometry.kind} {tool!r} in {strokes} strokes "
                f"({d * 100:.1f} cm off)",
                actions=actions + strokes,
                log=log,
            )
        fell = fell_message(world, name, start_pose)
        if fell:
            return SkillResult.fail(ErrorCode.object_fell, fell, actions=actions + strokes, log=log)
        slip = _slip(world, arm, held, cfg)
        if slip is not None:
            if regrasps < cfg.max_regrasps:
                regrasps += 1
                again, why = regrasp_tool(world, arm, held, cfg)
                log.append(f"{status} -> {slip}; set it down and grasped it again ({regrasps} of {cfg.max_regrasps})")
                if again is not None:
                    held, best, since_best = again, math.inf, 0
                    actions += 1
                    continue
                slip = f"{slip}, and grasping it again failed: {why}"
            return SkillResult.fail(
                ErrorCode.slipped,
                f"the tool {tool!r} {slip} after {strokes} strokes ({regrasps} re-grasps); grasp it again, nearer "
                "its middle, or use another tool",
                actions=actions + strokes,
                log=log,
            )
        if world.sim_time - start_time > time_budget_s:
            return SkillResult.fail(
                ErrorCode.timeout,
                f"the {time_budget_s:.0f} s time budget ran out after {strokes} tool strokes with {name!r} still "
                f"{d * 100:.1f} cm from the sub-goal",
                actions=actions + strokes,
                log=log,
            )
        if d < best * (1 - cfg.stall_progress):
            best, since_best = d, 0
        else:
            since_best += 1
        if since_best >= cfg.stall_strokes or strokes >= cfg.max_strokes:
            return SkillResult.fail(
                ErrorCode.push_stalled,
                f"{strokes} strokes with {tool!r} left {name!r} {d * 100:.1f} cm from the sub-goal and the last "
                f"{since_best} made no progress; the object may be blocked or the sub-goal out of the tool's reach",
                actions=actions + strokes,
                log=log,
            )
        length = pid(d, cfg.min_stroke_m, max(cfg.min_stroke_m, min(cfg.max_stroke_m, d)))
        hull = footprint(spec, pose)
        center = np.asarray(pose.position[:2], dtype=float)
        stroke_cfg = cfg if gap_extra == 0 else _with_gap(cfg, cfg.gap_m + gap_extra)
        outcome = ""
        error: MotionError | None = None
        hand_reach = 0.0
        for direction in stroke_directions(held.geometry, center, target, arm.base_position[:2], cfg):
            along = float(direction @ (target - center))
            stroke_len = float(np.clip(min(length, along), cfg.min_stroke_m, cfg.max_stroke_m))
            stroke = plan_stroke(held.geometry, hull, center, target, stroke_len, stroke_cfg, direction)
            end_tcp = tcp_for_tool(held, stroke.end, stroke.yaw, world.spec.table.height + cfg.tool_lift_m)[0]
            reach = float(np.hypot(*(np.asarray(end_tcp[:2]) - arm.base_position[:2])))
            hand_reach = reach if not hand_reach else min(hand_reach, reach)
            try:
                outcome = execute_stroke(world, arm, held, name, stroke, stroke_cfg)
                break
            except MotionError as exc:
                error = exc
        if not outcome:
            assert error is not None
            code = error.code
            if code is ErrorCode.ik_failure and hand_reach > TOOL_HAND_REACH_M:
                code = ErrorCode.out_of_reach
                error = MotionError(
                    code,
                    f"with {name!r} {d * 100:.1f} cm from the sub-goal, the next stroke needs the hand "
                    f"{hand_reach:.2f} m from the base, beyond its ~{TOOL_HAND_REACH_M:.2f} m reach with a tool held "
                    f"low; the sub-goal is out of the tool's reach ({error.message})",
                )
            return SkillResult.fail(
                code,
                f"cannot make stroke {strokes} with the tool {tool!r}: {error.message}",
                actions=actions + strokes,
                log=log,
            )
        strokes += 1
        if outcome == "landed":
            gap_extra = min(gap_extra + 0.01, 0.04)
            log.append(status + " -> the tool landed on the object; retrying with a wider gap")
            continue
        gap_extra = 0.0
        blocked = blocked + 1 if outcome == "blocked" else 0
        if blocked >= 2:
            return SkillResult.fail(
                ErrorCode.push_stalled,
                f"{name!r} is jammed: two strokes in a row met more than {_blocking_force(world, name, cfg):.0f} N "
                f"from the tool, {d * 100:.1f} cm from the sub-goal; something stands in its way",
                actions=actions + strokes,
                log=log,
            )
        log.append(
            status + f" -> {held.geometry.kind} stroke of {length * 100:.1f} cm along "
            f"{math.degrees(math.atan2(stroke.direction[1], stroke.direction[0])):.0f} deg"
        )


def _slip(world: World, arm: Arm, held: Held, cfg: ToolConfig) -> str | None:
    """How the tool slipped, from its measured pose against the hold recorded at the grasp; None when it did not."""
    if not _fingers_on(arm, held.name):
        return "dropped out of the gripper"
    drift, turned = _hold_drift(world, arm, held)
    if drift > cfg.slip_position_m or turned > cfg.slip_angle_deg:
        return f"slipped in the hand (it shifted {drift * 100:.1f} cm and turned {turned:.0f} deg since it was grasped)"
    return None


def regrasp_tool(world: World, arm: Arm, held: Held, cfg: ToolConfig) -> tuple[Held | None, str]:
    """Set a slipped tool down on the table (when still in the fingers), let go, and grasp it again where its
    geometry says; the new hold, or None and why not (it came to rest on its side, out of reach, ...)."""
    try:
        if _fingers_on(arm, held.name):
            rest_tool(world, arm, _measure_hold(world, arm, held.name, held.geometry), cfg)
        arm.open_gripper()
        here, orn = arm.fk(arm._q_cmd)
        arm.move_linear((here[0], here[1], here[2] + 0.05), orn, speed=VERTICAL_SPEED)
        arm.wait(0.3)
        # up and straight down again (the hand followed the slipped tool's hold), clear of everything for the grasp
        hand_x = quat_to_matrix(orn)[:, 0]
        up = (here[0], here[1], max(here[2] + 0.05, world.spec.table.height + 0.21))
        arm.move_linear(up, top_down_orientation(math.atan2(hand_x[1], hand_x[0])), speed=VERTICAL_SPEED)
    except MotionError as exc:
        return None, exc.message
    arm.holding = None
    arm.held_in_hand = None
    again, failure = grasp_tool(world, arm, held.name, cfg)
    return again, ("" if failure is None else failure.message)


def _with_gap(cfg: ToolConfig, gap: float) -> ToolConfig:
    from dataclasses import replace

    return replace(cfg, gap_m=gap)


__all__ = ["Held", "ToolConfig", "ToolGeometry", "grasp_tool", "plan_stroke", "tool_geometry", "tool_push"]
