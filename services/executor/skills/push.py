"""Push: drive an object on the table to a planar sub-goal (x, y, yaw) with short, re-planned pushes.

Following the paper's Low-Level Execution section:

1. **Translate.** With ``v = target - current`` (object centre, xy), push along ``v`` on the face
   opposite the motion, through the centre. The push length comes from a PID law on the distance.
2. **Align yaw.** Sample contact points along the faces, keep a spread-out subset by farthest
   point sampling, and push at the one whose inward normal turns the object the right way with the
   longest lever (preferring pushes that also reduce the position error). The push length comes
   from a PI law on the symmetry-aware yaw error, scaled by the lever.

Every push is short and planned from the object's pose as observed after the previous one, so the
loop corrects whatever the last push did. The pusher is the closed fingertips, hand pointing down,
moving across its closing axis (a flat face 4-5 cm wide); each push approaches from above at a
pre-contact point about 4 cm outside the face, descends to about half the object's height, pushes
at no more than 0.15 m/s, and retracts upward. Translation resumes whenever turning pushed the
object too far off (hysteresis), so the two phases interleave until both errors are under the
request's thresholds.

Failures: ``push_stalled`` (several pushes without progress, or the push budget spent),
``object_fell`` (off the table or tipped over), ``out_of_reach`` / ``ik_failure`` (no arm motion
for the push), ``timeout`` (the simulated-time budget ran out). What a failed push did to the
object stays done.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.scene import ObjectSpec, Shape
from adaptpnp.geometry import farthest_point_sampling, quat_to_matrix
from adaptpnp.sim.world import World
from services.executor.arm import (
    FINGERTIP_BELOW_TCP_M,
    FINGERTIP_CONTACT_BELOW_TCP_M,
    FINGERTIP_HALF_EXTENTS_M,
    HAND_ABOVE_FINGERTIP_M,
    STEPS_PER_WAYPOINT,
    TABLE_CLEARANCE_M,
    VERTICAL_SPEED,
    Arm,
    MotionError,
    top_down_orientation,
)
from services.executor.skills.base import (
    SkillResult,
    fell_message,
    lowest_point_z,
    orientation_error,
    position_error,
    signed_yaw_error,
    up_axis_change,
)
from services.executor.skills.planar import (
    contact_samples,
    first_contact,
    footprint,
    friction_radius,
    polygon_distance,
    ray_exit,
    rectangle,
)
from services.executor.skills.resting import heading_pose, plan_rise, resting_axis, tilt, tilt_axis

#: The push speed limit the feasibility study found safe, m/s.
MAX_PUSH_SPEED = 0.15
#: Tilt from the start pose the fall check always allows, and the margin it allows beyond a tilted goal's own tilt.
BASE_TILT_ALLOWANCE_RAD = math.radians(25.0)
GOAL_TILT_MARGIN_RAD = math.radians(15.0)
#: A goal tilted more than this is pushed by its heading only (its tilt comes from the fixture it rests on).
TILTED_GOAL_RAD = math.radians(5.0)
#: Sideways offset (across its heading) a tilted goal tolerates: the push then drives the object straight at the
#: fixture instead of diagonally (which turns a leaning card broadside), metres.
TILTED_GOAL_LATERAL_SLACK_M = 0.05
#: A tilted goal is reached only when the object's tilt is within this of the goal's: pushing a card into a wall's
#: chamfer stops short otherwise (its centre is in tolerance at 30 degrees when the goal leans at 60).
TILT_TOLERANCE_RAD = math.radians(8.0)
#: While the tilt falls short, the push aims this far past the goal, into the fixture (away from the lean), metres.
TILT_PUSH_ON_M = 0.015
#: A tilted goal (below ``TILT_PUSH_ON_MAX_RAD``) is reached only when the object is at most this short of it along
#: the push into its fixture, metres.
TILTED_GOAL_SHORT_M = 0.01
#: Heading error an object already tilted up on its fixture is allowed beyond the tolerance (it is not turned there).
TILTED_YAW_SLACK_RAD = math.radians(10.0)
#: Goals tilted more than this (standing) have no well-defined lean direction: no pushing on for them.
TILT_PUSH_ON_MAX_RAD = math.radians(75.0)
#: Fingertip height above the table a push keeps to when the object is tall enough (1.6 cm or more), metres.
#: Push heights are real fingertip heights: the push aims with ``FINGERTIP_CONTACT_BELOW_TCP_M`` (where contact
#: with the fingertips begins), not the arm's deeper box model, and its motions are height-checked the same way.
LOW_TIP_M = TABLE_CLEARANCE_M + 0.005
#: The lowest fingertip height any push uses (a card thinner than 1.6 cm, pushed at its mid-height): the arm's
#: table clearance plus 0.5 mm for the fingertips' sag while pushing, metres.
MIN_PUSH_TIP_M = TABLE_CLEARANCE_M + 0.0005
#: Least gap between the hand's lower face and a tall object's top while the fingertips push its face, metres.
HAND_CLEARANCE_M = 0.004
#: Pusher force (N) that counts as jammed while pushing an object up an incline.
CLIMB_BLOCKING_FORCE_N = 45.0


@dataclass(frozen=True)
class PushConfig:
    """Tuning of the push skill (defaults tuned on the Box task).

    What is the object's and what is not: the blocked-force limit scales with mass x friction
    (:func:`blocking_force`); the jam window is a pusher advance turned into control periods by the speed and the
    physics rate (:func:`jam_waypoints`); the stall test compares the error normalised by the request's own
    tolerances (``d / tol + yaw / tol_yaw``), so its count and relative progress are dimensionless. The yaw law turns
    the object by the push length over an effective lever, the contact's moment arm r plus ``yaw_lever_offset_m``
    (0.03 m, tuned on the Box); with ``yaw_lever_offset_m=None`` the offset is c^2 / r (:func:`effective_lever`:
    quasi-static pushing under Lynch's limit surface, c the footprint's friction radius,
    ``planar.friction_radius``). That derived law held the eight tasks (80/80) but not the families (73/80:
    Wall 8, Slope 9, Slot 7 against 10, 10, 9 with the constant; docs/executor.md), so it is not the default.
    """

    speed: float = 0.12  # m/s while in contact, at most MAX_PUSH_SPEED
    approach_m: float = 0.04  # pre-contact gap between pusher and face
    min_push_m: float = 0.004  # shortest push beyond contact
    max_push_m: float = 0.06  # longest push beyond contact
    # translation: PID on the centre distance (m -> m of push)
    trans_kp: float = 0.85
    trans_ki: float = 0.1
    trans_kd: float = 0.1
    # yaw: PI on the yaw error (rad -> m of push per m of effective lever)
    yaw_kp: float = 0.75
    yaw_ki: float = 0.15
    # added to the lever: the object turns about a point beyond its centre; None: c^2 / lever from the footprint
    # (effective_lever). 0.03 m stays the default: with None the families measured 73/80 against 77/80
    yaw_lever_offset_m: float | None = 0.03
    fps_points: int = 12  # contact candidates kept by farthest point sampling
    sample_spacing_m: float = 0.008
    corner_margin_m: float = 0.016  # pusher centre at least this far from a face's ends
    retranslate_factor: float = 2.0  # while turning, translate again once the distance exceeds this x tolerance
    stall_pushes: int = 8  # pushes without a new best error before giving up
    stall_progress: float = 0.03  # relative improvement that counts as progress
    max_pushes: int = 80
    settle_s: float = 0.12  # wait after each push for the object to stop sliding
    blocking_force_factor: float = 8.0  # x the sliding friction force: the object is jammed
    min_blocking_force_n: float = 20.0
    blocked_pushes: int = 2  # consecutive jammed strokes before reporting push_stalled
    # a stroke is jammed once the pusher has advanced this far with the force above the limit (jam_waypoints)
    jam_travel_m: float = 0.005

    def __post_init__(self) -> None:
        if not 0 < self.speed <= MAX_PUSH_SPEED:
            raise ValueError(f"push speed {self.speed} m/s must be in (0, {MAX_PUSH_SPEED}]")


@dataclass(frozen=True)
class PushPlan:
    """One planned push: where the pusher starts and ends (tool centre point, xy), and why."""

    kind: str  # "translate" or "rotate"
    start: np.ndarray  # pre-contact tool centre point (xy)
    end: np.ndarray  # where the push stops (xy)
    direction: np.ndarray  # unit push direction (xy)
    contact: np.ndarray  # the face point the pusher aims at (xy)
    length: float  # push distance beyond contact, metres
    lever: float = 0.0  # moment arm about the centre, metres (rotate only)
    edge_on: bool = False  # push with one finger's narrow outer side (along the closing axis): a near point contact


class _PID:
    """A discrete PID law with output limits and conditional integration (no wind-up while saturated)."""

    def __init__(self, kp: float, ki: float, kd: float = 0.0) -> None:
        self.kp, self.ki, self.kd = kp, ki, kd
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0
        self.previous: float | None = None

    def __call__(self, error: float, low: float, high: float) -> float:
        deriv = 0.0 if self.previous is None else error - self.previous
        self.previous = error
        out = self.kp * error + self.ki * (self.integral + error) + self.kd * deriv
        if low <= out <= high:
            self.integral += error
        return float(np.clip(out, low, high))


def _pusher_depth(edge_on: bool) -> tuple[float, float]:
    """Half extents of the fingertips along and across the push direction."""
    along_closing, across_closing = FINGERTIP_HALF_EXTENTS_M
    return (along_closing, across_closing) if edge_on else (across_closing, along_closing)


def _clearance_start(
    hull: np.ndarray, contact: np.ndarray, u: np.ndarray, approach: float, edge_on: bool = False
) -> np.ndarray:
    """Pre-contact tool centre point behind ``contact`` along ``-u`` whose fingertips stay clear of the outline."""
    half_depth, half_width = _pusher_depth(edge_on)
    back = half_depth + approach
    for _ in range(8):
        start = contact - u * back
        if polygon_distance(rectangle(start, u, half_depth, half_width), hull) >= 0.75 * approach:
            return start
        back += 0.01
    return contact - u * back


def plan_translation(
    hull: np.ndarray, center: np.ndarray, target: np.ndarray, length: float, cfg: PushConfig
) -> PushPlan:
    """Push along ``target - center`` through the centre, on the face opposite the motion."""
    v = target - center
    u = v / np.linalg.norm(v)
    contact, _ = ray_exit(hull, center, -u)
    # the pusher's flat face meets the outline where it first touches across its width, not on the centre line
    early = float(contact @ u) - first_contact(hull, center, u, FINGERTIP_HALF_EXTENTS_M[0])
    contact = contact - u * max(0.0, early)
    touch = contact - u * FINGERTIP_HALF_EXTENTS_M[1]
    start = _clearance_start(hull, contact, u, cfg.approach_m)
    return PushPlan("translate", start, touch + u * length, u, contact, length)


def rotation_candidates(
    hull: np.ndarray, center: np.ndarray, yaw_error: float, target: np.ndarray, cfg: PushConfig, seed: int
) -> list[tuple[float, np.ndarray, np.ndarray, float]]:
    """Contact points (by farthest point sampling) that turn the object the right way, best first.

    Returns ``(score, point, inward_normal, lever)`` tuples. The score is the lever arm, plus a bonus
    when pushing along the normal also moves the centre towards the target.
    """
    pts, normals = contact_samples(hull, spacing=cfg.sample_spacing_m, margin=cfg.corner_margin_m)
    if len(pts) == 0:
        return []
    idx = farthest_point_sampling(pts, cfg.fps_points, seed=seed)
    to_target = target - center
    dist = float(np.linalg.norm(to_target))
    out = []
    max_lever = 1e-9
    rows = []
    for i in idx:
        r = pts[i] - center
        n = normals[i]
        torque = float(r[0] * n[1] - r[1] * n[0])
        if torque * yaw_error <= 0:
            continue
        rows.append((pts[i], n, abs(torque)))
        max_lever = max(max_lever, abs(torque))
    for pt, n, lever in rows:
        along = float(n @ to_target) / dist if dist > 1e-6 else 0.0
        weight = min(1.0, dist / 0.02)
        out.append((lever / max_lever + 0.5 * weight * along, pt, n, lever))
    out.sort(key=lambda row: -row[0])
    return out


def plan_rotation(
    point: np.ndarray, normal: np.ndarray, lever: float, length: float, hull: np.ndarray, cfg: PushConfig
) -> PushPlan:
    """Push along a face's inward normal at ``point``."""
    touch = point - normal * _pusher_depth(True)[0]
    start = _clearance_start(hull, point, normal, cfg.approach_m, edge_on=True)
    return PushPlan("rotate", start, touch + normal * length, normal, point, length, lever, edge_on=True)


def push_tip_height(height: float) -> float:
    """Fingertip height above the table for pushing an object ``height`` tall (its world-z extent), metres.

    No lower than mid-height and the hand's lower face 8 mm above the object's top, whichever is lower (a short
    object is pushed low); never so low that the hand, which overhangs the fingertips along the push (2.4 cm
    across the closing axis, 7.6 cm along it), meets a tall object's top: its lower face stays
    ``HAND_CLEARANCE_M`` above it; and never below 8 mm above the table, except on an object thinner than
    1.6 cm, which is pushed at its mid-height, down to ``MIN_PUSH_TIP_M`` (so a 1 cm card meets the
    fingertips' faces over its upper half instead of passing under them).
    """
    tip = min(height / 2, height + 0.008 - HAND_ABOVE_FINGERTIP_M)
    tip = max(tip, height + HAND_CLEARANCE_M - HAND_ABOVE_FINGERTIP_M)
    return max(tip, min(LOW_TIP_M, height / 2), MIN_PUSH_TIP_M)


def top_z(spec: ObjectSpec, pose: Pose) -> float:
    """World z of the object's highest point: its box's highest corner; a mesh's from its contact hull (its box is
    centred on the body frame, but a rotated box's corners are not the body's: with the lowest point on the hull,
    centre + (centre - lowest) put a duck on its side's top 2 cm off, and the fingertips pressed its curved side
    into the table, "blocked" at 20 N)."""
    if spec.shape is Shape.mesh and spec.mesh is not None:
        from adaptpnp.assets import contact_vertices

        z = np.asarray(contact_vertices(spec.mesh), dtype=float) @ quat_to_matrix(pose.orientation)[2, :]
        return float(pose.position[2]) + float(z.max())
    return 2 * float(pose.position[2]) - lowest_point_z(spec, pose)


def push_heights(world: World, name: str, up: np.ndarray | None = None) -> tuple[float, float]:
    """Tool-centre-point heights for pushing (fingertips about half the object's height) and for transit.

    ``up``: the body axis the object rests with up (:func:`resting_axis`; found from the pose when not given).
    """
    spec = world.object_spec(name)
    top = world.spec.table.height
    pose = world.get_pose(name)
    up = resting_axis(spec, pose) if up is None else up
    low = lowest_point_z(spec, pose)
    high = top_z(spec, pose)
    # pushed at its own height above what it rests on (a card placed on a 2 cm pad: the fingertips used to stay
    # 8 mm above the table and push the pad, "no progress"); on the table the same as above the table
    base = max(low - top, 0.0)
    h = max(high - top - base, 0.001)
    tip = base + push_tip_height(h)
    if tilt(pose, up) > TILTED_GOAL_RAD:
        # a tilted object (leaning on a wall, lying on a ramp): push its low end, just above its lowest point
        tip = max(LOW_TIP_M, low - top + 0.008)
    tallest = max(2 * float(world.get_pose(o).position[2]) - top for o in world.object_names)
    safe_tip = max(tallest, h) + 0.05
    return top + tip + FINGERTIP_CONTACT_BELOW_TCP_M, top + safe_tip + FINGERTIP_CONTACT_BELOW_TCP_M


def blocking_force(world: World, name: str, cfg: PushConfig) -> float:
    """Pusher force (N) above which the object counts as blocked: a multiple of what sliding it takes."""
    spec = world.object_spec(name)
    mu = spec.friction * world.spec.table.friction  # pybullet multiplies the two lateral frictions
    return max(cfg.min_blocking_force_n, cfg.blocking_force_factor * mu * spec.mass * 9.81)


def jam_waypoints(world: World, cfg: PushConfig) -> int:
    """Consecutive control periods (waypoints of ``STEPS_PER_WAYPOINT`` physics steps) with the force above the
    limit that make a stroke jammed: as many as the pusher takes to advance ``cfg.jam_travel_m`` at the push speed
    (3 at 0.12 m/s and 240 Hz: one impact on a face lasts a period or two, a jam lasts)."""
    period = STEPS_PER_WAYPOINT * world.time_step
    return max(1, math.ceil(cfg.jam_travel_m / (cfg.speed * period) - 1e-9))


def execute_push(
    arm: Arm,
    plan: PushPlan,
    name: str,
    z_push: float,
    z_safe: float,
    cfg: PushConfig,
    z_end: float | None = None,
    level_m: float = 0.0,
) -> str:
    """Carry out one push: lift, transit above the pre-contact point, descend, push, retract up.

    Returns ``"pushed"``; ``"landed"`` (having touched nothing more) when the descent met the object,
    i.e. the pre-contact point was not clear; ``"blocked"`` when the pusher met a sustained force
    far above what sliding the object takes (it is jammed against something), which ends the stroke
    early. With ``z_end`` the stroke rises from ``z_push`` to it (an object pushed up an incline), after
    running level to ``level_m`` beyond the planned touch point (where the pusher meets the object's low edge).
    Raises :class:`MotionError` when the arm cannot make the motion.
    """
    z_end = z_push if z_end is None else z_end
    limit = blocking_force(arm.world, name, cfg)
    over, jam = 0, jam_waypoints(arm.world, cfg)

    def jammed() -> bool:
        nonlocal over
        over = over + 1 if arm.contact_force(name) > limit else 0
        return over >= jam

    heading = math.atan2(plan.direction[1], plan.direction[0]) + (math.pi / 2 if plan.edge_on else 0.0)
    yaw = arm.hand_yaw_for(heading, (*plan.start, z_push))
    orn = top_down_orientation(yaw)
    pos, _ = arm.fk(arm._q_cmd)
    if pos[2] < z_safe - 0.005:
        arm.move_linear((pos[0], pos[1], z_safe), speed=VERTICAL_SPEED)
    arm.transit((plan.start[0], plan.start[1], z_safe), orn, min_fingertip_z=z_safe - FINGERTIP_BELOW_TCP_M - 0.01)
    # the low moves are height-checked where the fingertips really are (push heights are real, see LOW_TIP_M)
    arm.move_linear(
        (plan.start[0], plan.start[1], z_push), orn, speed=VERTICAL_SPEED, stop_on_contact=name, mesh_tips=True
    )
    if arm.contacts(name):
        arm.move_linear((plan.start[0], plan.start[1], z_safe), orn, speed=VERTICAL_SPEED)
        return "landed"
    if z_end != z_push:
        # level up to the contact, then up the incline
        touch = plan.end - plan.direction * (plan.length - min(level_m, plan.length))
        stroke = arm.move_linear((touch[0], touch[1], z_push), orn, speed=cfg.speed, abort_if=jammed, mesh_tips=True)
        if not stroke.aborted:
            stroke = arm.move_linear(
                (plan.end[0], plan.end[1], z_end), orn, speed=cfg.speed, abort_if=jammed, mesh_tips=True
            )
    else:
        stroke = arm.move_linear(
            (plan.end[0], plan.end[1], z_end), orn, speed=cfg.speed, abort_if=jammed, mesh_tips=True
        )
    here = np.asarray(stroke.position[:2], dtype=float)
    back = here - plan.direction * 0.005
    arm.move_linear((back[0], back[1], float(stroke.position[2])), orn, speed=cfg.speed, mesh_tips=True)
    arm.wait(cfg.settle_s)
    arm.move_linear((back[0], back[1], z_safe), orn, speed=VERTICAL_SPEED)
    return "blocked" if stroke.aborted else "pushed"


def tilt_allowance(start: Pose, subgoal: Pose) -> float:
    """Largest change of the up-facing side (radians) the fall check accepts while pushing toward ``subgoal``.

    A flat goal allows 25 degrees. A tilted goal (a card to lean on a wall, ride up a ramp or tip into a
    slot) allows its own tilt from the start plus 15 degrees, never less than 25.
    """
    return max(BASE_TILT_ALLOWANCE_RAD, up_axis_change(subgoal, start) + GOAL_TILT_MARGIN_RAD)


def depth_allowance(world: World, spec: ObjectSpec, subgoal: Pose) -> float:
    """Lowest world z the object's lowest corner may reach: 2 cm below the table, or below a goal lower than it."""
    return min(world.spec.table.height, lowest_point_z(spec, subgoal)) - 0.02


def push_fell_message(world: World, name: str, start: Pose, subgoal: Pose) -> str | None:
    """Why the object counts as fallen, judged against what the (possibly tilted or sunken) sub-goal needs."""
    spec = world.object_spec(name)
    pose = world.get_pose(name)
    goal_low = lowest_point_z(spec, subgoal)
    goal_tilt = up_axis_change(subgoal, start)
    if goal_low >= world.spec.table.height - 0.02 and goal_tilt <= BASE_TILT_ALLOWANCE_RAD - GOAL_TILT_MARGIN_RAD:
        return fell_message(world, name, start)  # a flat goal on the table: the common check
    low = lowest_point_z(spec, pose)
    floor = depth_allowance(world, spec, subgoal)
    if low < floor:
        x, y, z = pose.position
        return (
            f"{name!r} fell off the table: it is at ({x:.3f}, {y:.3f}, {z:.3f}), its lowest point {low:.3f} m, "
            f"more than 2 cm below the lower of the table top and the sub-goal's lowest point ({floor + 0.02:.3f} m)"
        )
    turned = up_axis_change(pose, start)
    allowed = tilt_allowance(start, subgoal)
    if turned > allowed:
        return (
            f"{name!r} tipped over while being pushed: its up-facing side turned {math.degrees(turned):.0f} degrees, "
            f"more than the {math.degrees(allowed):.0f} the sub-goal's own tilt ({math.degrees(goal_tilt):.0f}) "
            "plus a margin allows; push lower or more slowly, or grasp it instead"
        )
    return None


def effective_lever(lever: float, friction_radius_m: float, cfg: PushConfig) -> float:
    """The push length per radian of turn at a contact ``lever`` metres from the centre, metres.

    Quasi-static pushing with uniform support pressure (Lynch's ellipsoidal limit surface): a push through a point
    at moment arm r turns the object about a centre of rotation c^2 / r beyond its centre, c its friction radius
    (the mean distance of its footprint from the centre), so a push of length L turns it L / (r + c^2 / r). A
    constant ``cfg.yaw_lever_offset_m`` replaces c^2 / r when set (the default: see :class:`PushConfig`).
    """
    if cfg.yaw_lever_offset_m is not None:
        return lever + cfg.yaw_lever_offset_m
    return lever + friction_radius_m**2 / max(lever, 1e-3)


def _tilted_goal_shortfall(pose: Pose, subgoal: Pose, up: np.ndarray, short: float) -> str:
    """What else keeps a tilted goal (a card pushed up into a fixture) from being reached, for a stall message:
    the tilt off the goal's by more than :data:`TILT_TOLERANCE_RAD`, or the object short of it along the push."""
    parts = []
    if abs(tilt(pose, up) - tilt(subgoal, up)) > TILT_TOLERANCE_RAD:
        now, goal, tol = (math.degrees(a) for a in (tilt(pose, up), tilt(subgoal, up), TILT_TOLERANCE_RAD))
        parts.append(f"tilted {now:.0f} deg against the sub-goal's {goal:.0f} (within {tol:.0f})")
    if short > TILTED_GOAL_SHORT_M:
        parts.append(f"{short * 100:.1f} cm short of it along the push into the fixture")
    return f", {' and '.join(parts)}," if parts else ""


def push(
    world: World,
    arm: Arm,
    name: str,
    subgoal: Pose,
    *,
    position_tolerance_m: float = 0.015,
    orientation_tolerance_deg: float = 5.0,
    time_budget_s: float = 120.0,
    seed: int = 0,
    config: PushConfig | None = None,
) -> SkillResult:
    """Push object ``name`` until its planar pose matches ``subgoal`` within the tolerances, or say why not."""
    cfg = config or PushConfig()
    spec = world.object_spec(name)
    tol_yaw = math.radians(orientation_tolerance_deg)
    start_time = world.sim_time
    start_pose = world.get_pose(name)
    target_xy = np.asarray(subgoal.position[:2], dtype=float)
    # a tilted sub-goal gets its tilt from a fixture: the push controls the centre and the heading only
    # the face it rests on, found from its pose in the world (whatever body axis the scene made its z)
    up = resting_axis(spec, start_pose)
    heading_only = tilt(subgoal, up) > TILTED_GOAL_RAD
    # a goal raised off the table (a card up a ramp) is reached by pushing the object up its incline
    climb = heading_only and lowest_point_z(spec, subgoal) > world.spec.table.height + 0.005
    log: list[str] = []
    trans_pid = _PID(cfg.trans_kp, cfg.trans_ki, cfg.trans_kd)
    yaw_pid = _PID(cfg.yaw_kp, cfg.yaw_ki)
    best = math.inf
    since_best = 0
    pushes = 0
    blocked = 0
    skip: set[tuple[int, int]] = set()

    reach = float(np.linalg.norm(np.asarray(subgoal.position) - (arm.base_position + np.array([0, 0, 0.333]))))
    if reach > 0.88:
        return SkillResult.fail(
            ErrorCode.out_of_reach,
            f"the sub-goal ({subgoal.position[0]:.3f}, {subgoal.position[1]:.3f}) is {reach:.2f} m from the arm's "
            "shoulder; the arm cannot push an object there (reach about 0.85 m)",
        )
    if arm.holding is not None:
        return SkillResult.fail(
            ErrorCode.invalid_request,
            f"the gripper holds {arm.holding!r}; release it before pushing (the pusher is the closed fingertips)",
        )
    try:
        arm.ensure_ready()
        if arm.aperture() > 0.002:
            arm.close_gripper(seconds=0.5)
    except MotionError as exc:
        return SkillResult.fail(exc.code, exc.message)

    while True:
        pose = world.get_pose(name)
        # how far the object still falls short of a tilted goal along the push into its fixture: a card left 1 cm
        # low on a ramp is within the position tolerance but offers no grasp
        short = 0.0
        if heading_only:
            # the fixture sets where along it the object comes to rest: drive it straight at the fixture
            goal_xy = np.asarray(subgoal.position[:2], dtype=float)
            along = tilt_axis(subgoal, up)
            off = np.asarray(pose.position[:2], dtype=float) - goal_xy
            side = off - along * float(off @ along)
            slack = float(np.linalg.norm(side))
            if slack > 1e-9:
                side *= min(1.0, TILTED_GOAL_LATERAL_SLACK_M / slack)
            target_xy = goal_xy + side
            into = -along  # toward the fixture: the object leans away from it
            if tilt(subgoal, up) < TILT_PUSH_ON_MAX_RAD and tilt(subgoal, up) - tilt(pose, up) > TILT_TOLERANCE_RAD:
                # not tilted up enough yet (its centre may be in tolerance): push on into the fixture
                target_xy = target_xy + into * TILT_PUSH_ON_M
            d = float(np.linalg.norm(np.asarray(pose.position[:2], dtype=float) - target_xy))
            if tilt(subgoal, up) < TILT_PUSH_ON_MAX_RAD:
                short = float((goal_xy - np.asarray(pose.position[:2], dtype=float)) @ into)
                if short > TILTED_GOAL_SHORT_M and d <= position_tolerance_m:
                    # in tolerance but short of the goal along the push: aim past it so the next push is not tiny
                    target_xy = target_xy + into * TILT_PUSH_ON_M
                    d = float(np.linalg.norm(np.asarray(pose.position[:2], dtype=float) - target_xy))
        else:
            d = position_error(pose, subgoal, planar=True)
        judged, goal = (heading_pose(pose, up), heading_pose(subgoal, up)) if heading_only else (pose, subgoal)
        dyaw = signed_yaw_error(spec, judged, goal)
        err_yaw = orientation_error(spec, judged, goal)
        if heading_only and tilt(pose, up) >= TILTED_GOAL_RAD:
            # up on the fixture the heading is no longer pushed (see the phase choice): it counts within a wider band
            err_yaw = max(0.0, err_yaw - TILTED_YAW_SLACK_RAD)
        status = f"push {pushes}: position error {d * 100:.1f} cm, orientation error {math.degrees(err_yaw):.1f} deg"
        tilt_ok = not heading_only or abs(tilt(pose, up) - tilt(subgoal, up)) <= TILT_TOLERANCE_RAD
        if d <= position_tolerance_m and err_yaw <= tol_yaw and short <= TILTED_GOAL_SHORT_M and tilt_ok:
            log.append(status + " -> aligned")
            return SkillResult.ok(
                f"{name!r} pushed to the sub-goal in {pushes} pushes "
                f"({d * 100:.1f} cm, {math.degrees(err_yaw):.1f} deg)",
                actions=pushes,
                log=log,
            )
        fell = push_fell_message(world, name, start_pose, subgoal)
        if fell:
            return SkillResult.fail(ErrorCode.object_fell, fell, actions=pushes, log=log)
        if world.sim_time - start_time > time_budget_s:
            return SkillResult.fail(
                ErrorCode.timeout,
                f"the {time_budget_s:.0f} s time budget ran out after {pushes} pushes with {name!r} still "
                f"{d * 100:.1f} cm and {math.degrees(err_yaw):.1f} deg from the sub-goal",
                actions=pushes,
                log=log,
            )
        metric = d / position_tolerance_m + err_yaw / tol_yaw
        if metric < best * (1 - cfg.stall_progress):
            best, since_best = metric, 0
        else:
            since_best += 1
        if since_best >= cfg.stall_pushes or pushes >= cfg.max_pushes:
            return SkillResult.fail(
                ErrorCode.push_stalled,
                f"{pushes} pushes left {name!r} {d * 100:.1f} cm and {math.degrees(err_yaw):.1f} deg from the sub-goal"
                f"{_tilted_goal_shortfall(pose, subgoal, up, short) if heading_only else ''} "
                f"and the last {since_best} made no progress; the object may be blocked or the sub-goal "
                "unreachable by pushing",
                actions=pushes,
                log=log,
            )

        # phase choice: translate first; align yaw once close; translate the last centimetres. Toward a tilted goal
        # the yaw is aligned while the object still lies flat on the table: a turning push on a card halfway up a
        # ramp or a chamfer slides it off sideways or over the top; within twice the tolerance it is left (the small
        # turning pushes that would take it the rest of the way stall, and once up the fixture the band is wider)
        if heading_only:
            mode = "rotate" if err_yaw > 2.0 * tol_yaw and tilt(pose, up) < TILTED_GOAL_RAD else "translate"
        elif d > cfg.retranslate_factor * position_tolerance_m:
            mode = "translate"
        elif err_yaw > tol_yaw:
            mode = "rotate"
        else:
            mode = "translate"

        hull = footprint(spec, pose)
        center = np.asarray(pose.position[:2], dtype=float)
        z_push, z_safe = push_heights(world, name, up)
        plans: list[PushPlan] = []
        if mode == "translate":
            yaw_pid.reset()
            length = trans_pid(d, cfg.min_push_m, max(cfg.min_push_m, min(cfg.max_push_m, d)))
            plans.append(plan_translation(hull, center, target_xy, length, cfg))
        else:
            trans_pid.reset()
            candidates = rotation_candidates(hull, center, dyaw, target_xy, cfg, seed + pushes)
            c = friction_radius(hull, center)
            lever_max = effective_lever(max((row[3] for row in candidates), default=0.0), c, cfg)
            drive = yaw_pid(abs(dyaw), cfg.min_push_m / lever_max, cfg.max_push_m / lever_max)
            for _score, pt, n, lever in candidates:
                key = (round(pt[0] * 200), round(pt[1] * 200))
                if key in skip:
                    continue
                length = float(np.clip(effective_lever(lever, c, cfg) * drive, cfg.min_push_m, cfg.max_push_m))
                plans.append(plan_rotation(pt, n, lever, length, hull, cfg))
            if not plans:
                return SkillResult.fail(
                    ErrorCode.push_stalled,
                    f"no face point of {name!r} can be pushed to turn it; {math.degrees(err_yaw):.1f} deg remain",
                    actions=pushes,
                    log=log,
                )
        error: MotionError | None = None
        done = False
        z_end, level, stroke_cfg = z_push, 0.0, cfg
        if climb:
            # getting the leading edge over the incline's foot takes a harder shove than sliding on the table
            stroke_cfg = replace(cfg, min_blocking_force_n=max(cfg.min_blocking_force_n, CLIMB_BLOCKING_FORCE_N))
        if climb and abs(tilt(pose, up) - tilt(subgoal, up)) < math.radians(5.0):
            # the object lies on the incline the goal is on and slides up it: push its low end face low down
            # and follow it up the incline instead of running into the support
            low = lowest_point_z(spec, pose) - world.spec.table.height
            z_push += max(TABLE_CLEARANCE_M + 0.002, low + 0.003) - max(LOW_TIP_M, low + 0.008)
            # the low end face lies this far beyond the outline
            level = float(up @ np.asarray(spec.size)) * math.sin(tilt(pose, up))
            z_end = z_push + plan_rise(pose, max(0.0, plans[0].length - level), up)
        for plan in plans[:4]:
            try:
                outcome = execute_push(arm, plan, name, z_push, z_safe, stroke_cfg, z_end=z_end, level_m=level)
            except MotionError as exc:
                error = exc
                continue
            done = outcome != "landed"
            blocked = blocked + 1 if outcome == "blocked" else 0
            if blocked >= cfg.blocked_pushes:
                limit = blocking_force(world, name, stroke_cfg)
                return SkillResult.fail(
                    ErrorCode.push_stalled,
                    f"{name!r} is blocked: {blocked} pushes in a row met more than {limit:.0f} N "
                    f"({cfg.blocking_force_factor:.0f} times what sliding it takes) and it is still "
                    f"{d * 100:.1f} cm from the sub-goal; something stands in its way",
                    actions=pushes + 1,
                    log=log,
                )
            if done:
                log.append(
                    status + f" -> {plan.kind} push of {plan.length * 100:.1f} cm along "
                    f"{math.degrees(math.atan2(plan.direction[1], plan.direction[0])):.0f} deg"
                    + (f" (lever {plan.lever * 100:.1f} cm)" if plan.kind == "rotate" else "")
                )
                break
            skip.add((round(plan.contact[0] * 200), round(plan.contact[1] * 200)))
        pushes += 1
        if not done and error is not None:
            return SkillResult.fail(
                error.code, f"cannot make the next {mode} push of {name!r}: {error.message}", actions=pushes, log=log
            )
