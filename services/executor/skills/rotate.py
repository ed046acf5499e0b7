"""Rotate: tip an object about one of its support edges onto the face the sub-goal rests on, down or (against
a fixed stop) up.

Following the paper's Low-Level Execution section: "identify the support edge of the 3D bounding
box closest to the target and apply forces on the opposite edge's normals to induce rotation about
that edge, aligning the object's orientation with the target's".

1. **Choose the edge.** The sub-goal (a 6D pose from the twin) names the face the object must rest
   on after the rotation: the body axis that points down in it. Tipping 90 degrees toward a
   horizontal direction ``u`` puts the face that now looks along ``u`` down, so each resting face
   adjacent to the current one has one (or, for a symmetric box, two opposite) tipping directions.
   Among the directions whose predicted orientation rests on the sub-goal's face (symmetry-aware),
   the skill takes the one whose support edge (the bottom edge on the ``u`` side) is closest to the
   sub-goal's position: the paper's "support edge closest to the target".
2. **Push on the opposite side, high** ("poke high on the side"): the closed fingertips, hand pointing down,
   touch the face opposite the support edge a few centimetres below the object's top and push along
   ``u``. A narrow face (the back of a book between its neighbours) is pushed with one finger's
   narrow side so the pusher never touches what stands beside it. The stroke's speed is regulated by
   the measured contact force (it slows to a stop as the force nears the cap, so the pusher never
   presses harder than ``force_limit_n``); a force held at the cap means the object is blocked. The
   stroke ends once the object has tilted past its balance angle plus a margin; gravity completes
   the rotation. The fingertips are never commanded below the object's mid-height nor below the table.
3. **Check.** After the object settles: it must still be on the table, rest on the sub-goal's face
   (within ``face_tolerance_deg`` of the sub-goal's up direction, symmetry-aware), and not have gone
   over onto a further face. Position is reported, not required: a rotation moves the object by
   about its own size, and the position is the next step's job (typically a push); the sub-goal's
   position chooses the edge.

**Standing up** (the new face lower in the body, the centre of mass rises) needs a support to pivot
against: pushed along ``u``, a box lying flat slides unless something holds its leading bottom edge (it
tips on its own only when ``friction * height > width / 2``: not the Box on the 0.5 table). The support is a
**stop** (:func:`adaptpnp.pivot.find_stop`, the same geometry the twin samples with): a fixed body that
meets the object's leading bottom edge within 6 cm ahead, over most of its length, at most a third of the
object's height tall (taller, it is a wall the top would hit), on which the stood-up object rests within
5 degrees (a step under its whole new face, or a low lip). Among the tipping directions onto the sub-goal's
face, supported ones go first, then the support edge nearest the sub-goal. The stroke
(:func:`_stroke_up`) pushes the object across the gap onto the stop, then lifts the pushed face about the
stop's top edge by sliding the fingertips *up* it with a regulated force, closed loop on the measured
pose and tilt (a plain push would hold it down by friction; see there), easing off near the balance angle
so gravity lays it on the new face without going over. With no support and too little friction the skill
fails with ``push_stalled`` before anything moves, saying so.

**Meshes** (:func:`~services.executor.skills.tipping.mesh_tip_plans`): the sub-goal is another of the mesh's resting
poses; the tip is toward the side its down side faces now, by the angle between it and straight down, about the
pivot its contact hull has on the table farthest that way, pushed from the hull's back with the same stroke.
Standing a mesh up (its centre rises) is refused before anything moves (``push_stalled``): there is no stop search
for a mesh, and where friction should have held the pivot the push slid it 2.4-6 cm (4 of 4). Measured
(docs/scenes.md): an upright duck tips onto its side, the bunny onto either side; other tip-downs slide (the
fingertips advancing along a face that rises as it tips hold it down by friction, as standing a box up showed).

Failures: ``push_stalled`` (the object did not rotate: blocked, or it slid instead of tipping, or
the stroke ran out; or standing up with nothing to pivot against), ``object_fell`` (off the table, or
over onto a face other than the sub-goal's), ``ik_failure`` / ``out_of_reach`` (no arm motion for the
push), ``timeout`` (the simulated-time budget ran out), ``invalid_plan`` (the sub-goal's face is not
adjacent to the current one, or the object is neither a box nor a mesh). What a failed push did to the object
stays done.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.scene import ObjectSpec, SceneSpec, Shape
from adaptpnp.geometry import box_corners, quat_to_matrix
from adaptpnp.pivot import MAX_LANDING_TILT_RAD, MAX_STOP_GAP_M, find_stop, tips_without_stop
from adaptpnp.sim.world import World
from services.executor.arm import (
    FINGERTIP_BELOW_TCP_M,
    FINGERTIP_HALF_EXTENTS_M,
    TABLE_CLEARANCE_M,
    VERTICAL_SPEED,
    Arm,
    MotionError,
    top_down_orientation,
)
from services.executor.skills.base import SkillResult, lowest_point_z, position_error
from services.executor.skills.tipping import TipPlan, face_error, mesh_tip_plans, tilt_from, tip_plans

#: The push speed limit the feasibility study found safe, m/s.
MAX_PUSH_SPEED = 0.15


@dataclass(frozen=True)
class RotateConfig:
    """Tuning of the rotate skill."""

    speed: float = 0.08  # m/s of the stroke while the contact force is low, at most MAX_PUSH_SPEED
    approach_m: float = 0.04  # pre-contact gap between pusher and face
    below_top_m: float = 0.03  # fingertip bottoms this far below the object's top: poke high
    max_stroke_m: float = 0.24  # longest stroke beyond the pre-contact point
    force_limit_n: float = 20.0  # the stroke slows to a stop as the contact force nears this
    stalled_s: float = 0.5  # force held at the cap this long without tilting: blocked
    tilt_margin_deg: float = 12.0  # push until the tilt exceeds the balance angle by this
    face_tolerance_deg: float = 15.0  # resting face matches the sub-goal's within this
    settle_max_s: float = 3.0
    attempts: int = 2
    slide_limit_m: float = 0.03  # the object moved this far along the push without tilting: it slides
    flat_face_width_m: float = 2 * FINGERTIP_HALF_EXTENTS_M[0] + 0.004  # narrower faces: a finger side, or on top
    narrow_contact: str = "edge"  # "edge": poke a narrow face with one finger's side; "top": press and drag
    below_top_narrow_m: float = 0.03  # fingertip bottoms this far below the top when poking with a finger's side
    press_force_n: float = 8.0  # regulated normal force of the press-and-drag
    press_gain_m_per_n: float = 0.0001  # admittance: height change per tick per newton of force error
    press_step_max_m: float = 0.0015  # largest height change per tick
    press_inset_m: float = 0.006  # gap between the pads' leading end and the top face's edge over the support edge
    stand_ramp_deg: float = 20.0  # standing up: the stroke slows over the last this many degrees before done
    stop_max_height_ratio: float = 1 / 3  # standing up: a stop is at most this fraction of the object's height
    stand_contact_high_m: float = 0.005  # standing up: the contact slides up the pushed face to this far under its top
    stand_slip_speed: float = 0.005  # standing up: the contact creeps up the face this fast while stuck, m/s
    stand_force_n: float = 4.0  # standing up: regulated force on the face (its friction lifts the face)
    stand_rate_deg_s: float = 15.0  # standing up: above this tilt rate the press eases off (no overshoot)
    stand_hold_s: float = 1.0  # standing up: the pusher holds still this long after the tip while it lands
    stand_gain_m_per_n: float = 0.00002  # standing up: admittance of the press into the face, m per tick per N
    stand_depth_max_m: float = 0.015  # standing up: the fingertips press at most this far into the face

    def __post_init__(self) -> None:
        if not 0 < self.speed <= MAX_PUSH_SPEED:
            raise ValueError(f"rotate push speed {self.speed} m/s must be in (0, {MAX_PUSH_SPEED}]")


def _hull_z(spec: ObjectSpec, pose: Pose) -> tuple[float, float] | None:
    """A mesh's lowest and highest point (world z) from its contact shape's convex hull; None for other shapes."""
    if spec.mesh is None:
        return None
    from adaptpnp.assets import contact_vertices

    z = contact_vertices(spec.mesh) @ quat_to_matrix(pose.orientation)[2, :] + float(pose.position[2])
    return float(z.min()), float(z.max())


def _object_top(spec: ObjectSpec, pose: Pose) -> float:
    hull = _hull_z(spec, pose)
    return hull[1] if hull is not None else 2 * float(pose.position[2]) - lowest_point_z(spec, pose)


def _fell_off(world: World, spec: ObjectSpec, name: str) -> str | None:
    pose = world.get_pose(name)
    top = world.spec.table.height
    low = lowest_point_z(spec, pose)
    if low < top - 0.02:
        x, y, z = pose.position
        return f"{name!r} fell off the table while being rotated: it is at ({x:.3f}, {y:.3f}, {z:.3f})"
    return None


def _stroke(
    arm: Arm,
    name: str,
    start: np.ndarray,
    direction: np.ndarray,
    z: float,
    orn: tuple[float, float, float, float],
    plan: TipPlan,
    start_q: tuple[float, ...],
    cfg: RotateConfig,
) -> str:
    """Advance the pusher along ``direction`` with force-regulated speed until the object tilts far enough.

    Returns ``"tipped"`` (tilt past the balance angle plus the margin), ``"blocked"`` (the force sat at
    the cap without the object tilting, or the pusher touched a fixture), ``"slid"`` (the object
    slid ``slide_limit_m`` along the push without tilting, or the stroke ran out after touching it)
    or ``"missed"`` (the stroke ran out without touching the object).
    """
    world = arm.world
    spec = world.object_spec(name)
    dt = 4 * world.time_step
    done_tilt = plan.balance_angle + math.radians(cfg.tilt_margin_deg)
    below_top = _object_top(spec, world.get_pose(name)) - (z - FINGERTIP_BELOW_TCP_M)
    travelled = 0.0
    at_cap = 0.0
    touched = False
    q_prev = arm._q_cmd
    c0 = np.asarray(world.get_pose(name).position[:2], dtype=float)
    max_stroke = min(cfg.max_stroke_m, plan.width + 0.5 * plan.height + cfg.approach_m)
    while travelled < max_stroke:
        if any(arm.contacts(f.name) for f in world.spec.fixtures):
            return "blocked"
        pose = world.get_pose(name)
        tilt = tilt_from(pose.orientation, start_q)
        moved = float((np.asarray(pose.position[:2]) - c0) @ direction)
        if tilt < math.radians(5.0) and moved > cfg.slide_limit_m:
            return "slid"
        force = arm.contact_force(name)
        touched = touched or force > 0.0
        # regulated advance: full speed when free, slowing linearly to zero as the force reaches the cap
        scale = float(np.clip(1.0 - force / cfg.force_limit_n, 0.0, 1.0))
        at_cap = at_cap + dt if scale < 0.05 else 0.0
        if at_cap >= cfg.stalled_s:
            return "blocked"
        travelled += cfg.speed * dt * max(scale, 0.0)
        wp = start + direction * travelled
        # the far top corner rises as the object tips: raise the pusher with it so the hand stays above it
        top_now = (
            _object_top(spec, pose)
            if spec.mesh is not None
            else float(box_corners(pose.position, pose.orientation, spec.size)[:, 2].max())
        )
        z = max(z, min(z + 0.003, top_now - below_top + FINGERTIP_BELOW_TCP_M))
        q = arm.refine_ik((wp[0], wp[1], z), orn, q_prev)
        if q is None:
            q = arm.solve_ik((wp[0], wp[1], z), orn, q_seed=q_prev, restarts=4)
        arm._q_cmd = q
        arm._command(q)
        world.step(4)
        q_prev = q
        if tilt_from(world.get_pose(name).orientation, start_q) >= done_tilt:
            return "tipped"
    return "slid" if touched else "missed"


def _press_drag(
    arm: Arm,
    name: str,
    start: np.ndarray,
    direction: np.ndarray,
    z_top: float,
    orn: tuple[float, float, float, float],
    plan: TipPlan,
    start_q: tuple[float, ...],
    cfg: RotateConfig,
) -> str:
    """Press the fingertip pads on the object's top with a regulated normal force and drag along ``direction``.

    The height is not position-commanded into the object: every tick it moves by
    ``press_gain_m_per_n`` times the force error (an admittance law), so the pads follow the top as it
    tilts and the normal force stays near ``press_force_n``. Friction at the pads drags the top over
    the support edge. Same outcomes as :func:`_stroke` (``"missed"``: the pads never reached the force).
    """
    world = arm.world
    dt = 4 * world.time_step
    done_tilt = plan.balance_angle + math.radians(cfg.tilt_margin_deg)
    floor = world.spec.table.height + min(plan.new_height, plan.height) / 2 + TABLE_CLEARANCE_M
    z = z_top + 0.004 + FINGERTIP_BELOW_TCP_M
    q_prev = arm._q_cmd
    xy = start.copy()
    travelled = 0.0
    pressed = False
    at_cap = 0.0
    c0 = np.asarray(world.get_pose(name).position[:2], dtype=float)
    max_ticks = round(8.0 / dt)
    for _ in range(max_ticks):
        if any(arm.contacts(f.name) for f in world.spec.fixtures):
            return "blocked"
        force = arm.contact_force(name)
        pose = world.get_pose(name)
        tilt = tilt_from(pose.orientation, start_q)
        if tilt >= done_tilt:
            return "tipped"
        moved = float((np.asarray(pose.position[:2]) - c0) @ direction)
        if tilt < math.radians(5.0) and moved > cfg.slide_limit_m:
            return "slid"
        pressed = pressed or force >= 0.5 * cfg.press_force_n
        at_cap = at_cap + dt if force > 3 * cfg.press_force_n else 0.0
        if at_cap >= cfg.stalled_s:
            return "blocked"
        dz = float(
            np.clip(cfg.press_gain_m_per_n * (force - cfg.press_force_n), -cfg.press_step_max_m, cfg.press_step_max_m)
        )
        z = max(floor + FINGERTIP_BELOW_TCP_M, z + dz)
        if pressed:
            scale = float(np.clip(1.5 - force / (2 * cfg.press_force_n), 0.0, 1.0))
            travelled += cfg.speed * 0.5 * dt * scale
            xy = start + direction * travelled
            if travelled > cfg.max_stroke_m:
                break
        q = arm.refine_ik((xy[0], xy[1], z), orn, q_prev)
        if q is None:
            q = arm.solve_ik((xy[0], xy[1], z), orn, q_seed=q_prev, restarts=4)
        arm._q_cmd = q
        arm._command(q)
        world.step(4)
        q_prev = q
        if z <= floor + FINGERTIP_BELOW_TCP_M + 1e-6 and not pressed:
            return "missed"
    return "slid" if pressed else "missed"


def push_height(
    spec: ObjectSpec, pose: Pose, plan: TipPlan, table: float, cfg: RotateConfig, attempt: int = 0
) -> float:
    """Height of the fingertip bottoms above the table for the stroke: high on the face, never below its middle
    (standing up, the contact slides up the face from there)."""
    top = _object_top(spec, pose) - table
    return max(plan.height / 2, top - cfg.below_top_m - 0.01 * attempt, TABLE_CLEARANCE_M + 0.005)


def with_support(scene: SceneSpec, spec: ObjectSpec, pose: Pose, plan: TipPlan, cfg: RotateConfig) -> TipPlan:
    """A stand-up plan with the stop that holds its support edge (or the free-pivot flag); tipping down as it is."""
    if not plan.stands_up:
        return plan
    if spec.mesh is not None:
        # no stop search for a mesh (the stop geometry is a box's), and friction alone did not hold a mesh's pivot:
        # 4 of 4 stand-ups tried with friction x push height above the lever slid the mesh 2.4-6 cm (docs/scenes.md)
        return replace(plan, free_pivot=False)
    stop = find_stop(scene, spec, pose, plan.direction, max_height=plan.height * cfg.stop_max_height_ratio)
    free = stop is None and tips_without_stop(spec.friction * scene.table.friction, plan.height, plan.width)
    return replace(plan, stop=stop, free_pivot=free)


def _stroke_up(
    arm: Arm,
    name: str,
    start: np.ndarray,
    direction: np.ndarray,
    z: float,
    orn: tuple[float, float, float, float],
    plan: TipPlan,
    start_q: tuple[float, ...],
    cfg: RotateConfig,
) -> str:
    """Stand the object up: close the gap to the stop, then lift the pushed face by sliding up it, closed loop.

    1. **Close the gap.** Push along ``direction`` at height ``z`` (force-regulated, as :func:`_stroke`) until
       the object has slid the gap to the stop (or starts to tilt); the stop then holds its leading bottom
       edge and the pivot is the stop's near top edge.
    2. **Pivot.** A push that advances along the face cannot stand a flat box up: the touched point of its
       back face rises (about the pivot) faster than it advances, the pusher slides *down* the face
       relative to it, and that friction (fingertips 1.0 x box 1.0) holds the face down (docs/executor.md
       has the measurements). So the fingertips' bottom front edge is placed on
       the face from the measured pose every tick, at a contact height ``t_face`` that climbs from where the
       push began to ``stand_contact_high_m`` under the face's top edge in proportion to the tilt (and at
       ``stand_slip_speed`` while the tilt does not grow): sliding *up* the face, the pads' friction lifts
       it, with a lever of the whole width (a contact that stops climbing is wedged by that friction). The press
       into the face along its normal is an admittance on the contact force toward ``stand_force_n`` (zero
       while the tilt rate exceeds ``stand_rate_deg_s``, and scaled to a quarter over the last
       ``stand_ramp_deg`` before the balance angle plus the margin), so the object arrives slowly and
       gravity lays it on the new face without going over it.

    Outcomes as :func:`_stroke`: ``"tipped"``; ``"blocked"`` (the pusher touched a fixture, the force sat
    above the cap, or the tilt stopped growing under the regulated force); ``"slid"`` (the object slid past
    the stop's gap without tilting, or the contact reached the face's top edge and the tilt stopped);
    ``"missed"``.
    """
    world = arm.world
    spec = world.object_spec(name)
    dt = 4 * world.time_step
    # past the balance angle by the margin, but never closer to the new face than half the way left: pushing on
    # toward 90 degrees pushes a box with a high balance angle (a book over a tall step: 77 degrees) over it
    done_tilt = plan.balance_angle + min(math.radians(cfg.tilt_margin_deg), (math.pi / 2 - plan.balance_angle) / 2)
    gap = plan.stop.gap if plan.stop is not None else 0.0
    pivot_z = world.spec.table.height + (plan.stop.height if plan.stop is not None else 0.0)
    slide_allowed = gap + cfg.slide_limit_m
    ramp = math.radians(cfg.stand_ramp_deg)
    at_cap = 0.0
    touched = False
    q_prev = arm._q_cmd
    c0 = np.asarray(world.get_pose(name).position[:2], dtype=float)
    travelled = 0.0
    pivot: np.ndarray | None = None  # (along, z) of the pivot in the push's vertical plane, from ``start``
    back_body = up_body = u_body = np.zeros(3)  # the pushed face's bottom edge and world up, in the body frame then
    t_face = t0 = depth = 0.0  # height of the contact on the pushed face; how far the fingertips press into it
    tcp_minus_touch = np.zeros(2)  # from the fingertips' bottom front edge to the TCP, in the push's plane
    best_tilt, since_gain = 0.0, 0.0
    tilt_prev = 0.0
    half = float((plan.push_point - start) @ direction) - cfg.approach_m  # pusher centre to its front
    along_z = np.array([0.0, z])
    max_ticks = round(20.0 / dt)

    def plane(xyz: np.ndarray) -> np.ndarray:
        return np.array([float((xyz[:2] - start) @ direction), float(xyz[2])])

    for _ in range(max_ticks):
        if any(arm.contacts(f.name) for f in world.spec.fixtures):
            return "blocked"
        pose = world.get_pose(name)
        tilt = tilt_from(pose.orientation, start_q)
        if tilt >= done_tilt:
            return "tipped"
        moved = float((np.asarray(pose.position[:2]) - c0) @ direction)
        contacts = arm.contacts(name)
        force = float(sum(c[9] for c in contacts))
        touched = touched or force > 0.0
        scale = float(np.clip(1.0 - force / cfg.force_limit_n, 0.0, 1.0))
        m = quat_to_matrix(pose.orientation)
        if tilt < math.radians(5.0) and moved > slide_allowed:
            return "slid"  # nothing holds the support edge: it slides instead of pivoting
        if pivot is None:
            if contacts and (moved >= gap - 0.003 or tilt > math.radians(1.5)):
                # at the stop: the pivot lies under the leading face as the object is now; the pusher now rides
                # just under the top edge of the face it pushes (the edge opposite the pivot)
                along = int(np.argmax([abs(float(m[:2, i] @ direction)) for i in range(3)]))
                lead_face = float((np.asarray(pose.position[:2]) - start) @ direction) + spec.size[along] / 2
                pivot = np.array([lead_face, pivot_z])
                u_body = m.T @ np.array([direction[0], direction[1], 0.0])
                up_body = m.T @ np.array([0.0, 0.0, 1.0])
                back_body = -u_body * spec.size[along] / 2 - up_body * plan.height / 2  # pushed face's bottom edge
                # the fingertips' bottom front edge is what touches the face once it tilts (the fingers flare
                # by 0.5 mm per cm upward, so on the upright face they touch at its top edge first)
                tcp = plane(np.asarray(arm.tcp_pose()[0], dtype=float))
                tcp_minus_touch = np.array([-half, FINGERTIP_BELOW_TCP_M])
                t_face = t0 = float(tcp[1] - FINGERTIP_BELOW_TCP_M - lowest_point_z(spec, pose))
                depth = 0.0
                best_tilt, since_gain = tilt, 0.0
                tilt_prev = tilt
                at_cap = 0.0
            else:
                at_cap = at_cap + dt if scale < 0.05 else 0.0
                if at_cap >= cfg.stalled_s:
                    return "blocked"
                travelled += cfg.speed * dt * scale
                if travelled > plan.width + gap + cfg.approach_m + 0.02:
                    return "slid" if touched else "missed"
                along_z = np.array([travelled, z])
        if pivot is not None:
            # closed loop on the measured pose: the fingertips' bottom front edge touches the pushed face at
            # ``t_face`` above its bottom edge, pressed in by ``depth`` (admittance on the contact force), and
            # slides up the face as the tilt grows (creeping while it does not): sliding up, the
            # fingertips' friction lifts the face instead of holding it down
            slow = float(np.clip((done_tilt - tilt) / ramp, 0.25, 1.0))
            t_max = plan.height - cfg.stand_contact_high_m
            rate = (tilt - tilt_prev) / dt
            tilt_prev = tilt
            planned = t0 + (t_max - t0) * tilt / done_tilt
            creep = cfg.stand_slip_speed * dt if rate < math.radians(2.0) else 0.0  # only while it does not turn
            t_face = min(t_max, max(t_face + creep, planned))
            point = plane(np.asarray(pose.position) + m @ (back_body + up_body * t_face))
            wanted = cfg.stand_force_n * slow if rate < math.radians(cfg.stand_rate_deg_s) else 0.0
            depth = float(
                np.clip(
                    depth + cfg.stand_gain_m_per_n * (wanted - force),
                    -0.005,
                    cfg.stand_depth_max_m,
                )
            )
            if tilt > best_tilt + math.radians(0.5):
                best_tilt, since_gain = tilt, 0.0
            else:
                since_gain += dt
            if since_gain >= 4 * cfg.stalled_s and force >= 0.5 * cfg.stand_force_n:
                return "blocked"
            if force > cfg.force_limit_n:
                at_cap += dt
                if at_cap >= cfg.stalled_s:
                    return "blocked"
            else:
                at_cap = 0.0
            if since_gain >= 4 * cfg.stalled_s and t_face >= t_max:
                return "slid"  # the fingertips reached the face's top edge and the object stopped turning
            inward = m @ u_body  # the pushed face's inward normal, world
            inward_plane = np.array([float(inward[:2] @ direction), float(inward[2])])
            along_z = point + tcp_minus_touch + depth * inward_plane / max(float(np.linalg.norm(inward_plane)), 1e-6)
        wp = start + direction * along_z[0]
        q = arm.refine_ik((wp[0], wp[1], along_z[1]), orn, q_prev)
        if q is None:
            q = arm.solve_ik((wp[0], wp[1], along_z[1]), orn, q_seed=q_prev, restarts=4)
        arm._q_cmd = q
        arm._command(q)
        world.step(4)
        q_prev = q
    return "blocked" if touched else "missed"


def _plans(world: World, spec: ObjectSpec, pose: Pose, subgoal: Pose, tol: float) -> list[TipPlan]:
    """The tipping moves onto the sub-goal's face: a box's about its edges, a mesh's about its hull's support."""
    if spec.mesh is not None:
        return mesh_tip_plans(spec, pose, subgoal)
    return tip_plans(spec, pose, subgoal, tol)


def rotate(
    world: World,
    arm: Arm,
    name: str,
    subgoal: Pose,
    *,
    time_budget_s: float = 60.0,
    seed: int = 0,
    config: RotateConfig | None = None,
) -> SkillResult:
    """Tip object ``name`` about a support edge so it rests on the sub-goal's face, or say why not."""
    del seed  # the skill is deterministic; the argument keeps the skills' common signature
    cfg = config or RotateConfig()
    spec = world.object_spec(name)
    tol = math.radians(cfg.face_tolerance_deg)
    start_time = world.sim_time
    log: list[str] = []
    if spec.shape is not Shape.box and spec.mesh is None:
        return SkillResult.fail(
            ErrorCode.invalid_plan,
            f"rotate tips boxes and meshes about a support edge; {name!r} is a {spec.shape.value}: push or grasp it "
            "instead",
        )
    if arm.holding is not None:
        return SkillResult.fail(
            ErrorCode.invalid_plan,
            f"the gripper holds {arm.holding!r}; release it before rotating (the pusher is the closed fingertips)",
        )
    pose = world.get_pose(name)
    if face_error(spec, pose.orientation, subgoal.orientation) <= tol:
        return SkillResult.ok(
            f"{name!r} already rests on the sub-goal's face; nothing to rotate "
            f"({position_error(pose, subgoal, planar=True) * 100:.1f} cm from the sub-goal)"
        )
    plans = _plans(world, spec, pose, subgoal, tol)
    if not plans:
        return SkillResult.fail(
            ErrorCode.invalid_plan,
            f"the sub-goal's resting face of {name!r} is not adjacent to the face it rests on now "
            f"({math.degrees(face_error(spec, pose.orientation, subgoal.orientation)):.0f} degrees away): "
            "one rotation about a support edge cannot reach it; rotate twice or choose another sub-goal",
        )
    plans = [with_support(world.spec, spec, pose, p, cfg) for p in plans]
    usable = sorted((p for p in plans if p.supported), key=lambda p: (p.stop is None, p.edge_distance))
    if not usable and spec.mesh is not None:
        return SkillResult.fail(
            ErrorCode.push_stalled,
            f"turning {name!r} onto the sub-goal's resting pose stands it up (its centre rises from "
            f"{plans[0].height / 2 * 100:.1f} to {plans[0].new_height / 2 * 100:.1f} cm): a push slides a mesh instead "
            "and the skill finds no stop for a mesh; nothing was moved. Choose a resting pose it tips down onto, or "
            "grasp it",
            log=log,
        )
    if not usable:
        p = plans[0]
        mu = spec.friction * world.spec.table.friction
        return SkillResult.fail(
            ErrorCode.push_stalled,
            f"standing {name!r} up onto a face {p.new_height * 100:.0f} cm tall needs a support to pivot against, and "
            f"none is there: no fixed stop at most {p.height * cfg.stop_max_height_ratio * 100:.1f} cm tall meets its "
            f"leading bottom edge within {MAX_STOP_GAP_M * 100:.0f} cm ahead (and lets it land within "
            f"{math.degrees(MAX_LANDING_TILT_RAD):.0f} degrees) on any side it could tip toward, and friction "
            f"{mu:.2f} x its {p.height * 100:.1f} cm height is less than half its {p.width * 100:.0f} cm width, so a "
            "push would slide it instead of tipping it; nothing was moved. Push it against a low fixed stop first, "
            "or choose a sub-goal on a lower face",
            log=log,
        )
    plan = usable[0]
    how = ""
    if plan.stands_up:
        how = (
            f"; standing up over {plan.stop.fixture!r} ({plan.stop.height * 100:.1f} cm tall, "
            f"{plan.stop.gap * 100:.1f} cm ahead)"
            if plan.stop is not None
            else "; standing up, friction holding the support edge"
        )
    log.append(
        f"tipping toward ({plan.direction[0]:+.2f}, {plan.direction[1]:+.2f}) about the support edge "
        f"{plan.edge_distance * 100:.1f} cm from the sub-goal "
        f"(balance angle {math.degrees(plan.balance_angle):.0f} deg){how}"
    )
    try:
        arm.ensure_ready()
        if arm.aperture() > 0.002:
            arm.close_gripper(seconds=0.5)
    except MotionError as exc:
        return SkillResult.fail(exc.code, exc.message, log=log)

    actions = 0
    for attempt in range(cfg.attempts):
        pose = world.get_pose(name)
        if attempt > 0:
            plans = [with_support(world.spec, spec, pose, p, cfg) for p in _plans(world, spec, pose, subgoal, tol)]
            plans = sorted((p for p in plans if p.supported), key=lambda p: (p.stop is None, p.edge_distance))
            if not plans:
                break
            plan = plans[0]
        if world.sim_time - start_time > time_budget_s:
            return SkillResult.fail(
                ErrorCode.timeout,
                f"the {time_budget_s:.0f} s time budget ran out after {actions} pushes without tipping {name!r}",
                actions=actions,
                log=log,
            )
        top_z = _object_top(spec, pose)
        table = world.spec.table.height
        mid = table + plan.height / 2
        tip_z = table + push_height(spec, pose, plan, table, cfg, attempt)
        z_push = tip_z + FINGERTIP_BELOW_TCP_M
        tallest = max(_object_top(world.object_spec(o), world.get_pose(o)) for o in world.object_names)
        fixtures_top = max((float(f.pose.position[2]) + max(f.size) / 2 for f in world.spec.fixtures), default=table)
        z_safe = max(tallest, fixtures_top, top_z) + 0.05 + FINGERTIP_BELOW_TCP_M
        u = plan.direction
        q_start = pose.orientation
        narrow = plan.face_width < cfg.flat_face_width_m
        on_top = narrow and cfg.narrow_contact == "top" and not plan.stands_up
        along_closing, across_closing = FINGERTIP_HALF_EXTENTS_M
        if on_top:
            # a face narrower than the flat pusher: press the pads on top, their leading end just short of
            # the edge above the support edge, closing axis along the drag so the pads stay on the top face
            start = plan.edge_point - u * (along_closing + cfg.press_inset_m)
            heading = math.atan2(u[1], u[0]) + math.pi / 2
            z_push = top_z + 0.004 + FINGERTIP_BELOW_TCP_M
        elif narrow:  # one finger's narrow outer side, 2.2 cm wide: clear of what stands beside the face
            start = plan.push_point - u * (along_closing + cfg.approach_m)
            heading = math.atan2(u[1], u[0]) + math.pi / 2
            z_push = max(mid, top_z - cfg.below_top_narrow_m) + FINGERTIP_BELOW_TCP_M
        else:
            start = plan.push_point - u * (across_closing + cfg.approach_m)
            heading = math.atan2(u[1], u[0])
        yaw = arm.hand_yaw_for(heading, (start[0], start[1], z_push))
        orn = top_down_orientation(yaw)
        try:
            here, _ = arm.fk(arm._q_cmd)
            if here[2] < z_safe - 0.005:
                arm.move_linear((here[0], here[1], z_safe), speed=VERTICAL_SPEED)
            arm.transit((start[0], start[1], z_safe), orn, min_fingertip_z=z_safe - FINGERTIP_BELOW_TCP_M - 0.01)
            arm.move_linear((start[0], start[1], z_push), orn, speed=VERTICAL_SPEED, stop_on_contact=name)
            if on_top:
                outcome = _press_drag(arm, name, start, u, top_z, orn, plan, q_start, cfg)
            elif arm.contacts(name):
                arm.move_linear((start[0], start[1], z_safe), orn, speed=VERTICAL_SPEED)
                log.append(f"attempt {attempt}: the descent met {name!r}; the approach point is not clear")
                actions += 1
                continue
            elif plan.stands_up and spec.mesh is None:
                outcome = _stroke_up(arm, name, start, u, z_push, orn, plan, q_start, cfg)
            else:
                outcome = _stroke(arm, name, start, u, z_push, orn, plan, q_start, cfg)
            actions += 1
            if plan.stands_up and outcome == "tipped":
                # hold the fingertips where they are while it lands: the impact on the new face's front edge
                # rocks it back (a book stood on its spine fell back from 88 degrees), and the held pusher,
                # past the balance angle, stops the rock short of it
                arm.wait(cfg.stand_hold_s)
            here, _ = arm.tcp_pose()
            if plan.stands_up:  # lift off the pushed face first: drawn back on it, the pads drag it back
                arm.move_linear((here[0], here[1], here[2] + 0.03), orn, speed=VERTICAL_SPEED / 2)
                here, _ = arm.tcp_pose()
            back = here[:2] - u * (0.0 if on_top else 0.03)
            lift = here[2] + 0.01 if on_top else here[2] if plan.stands_up else z_push
            arm.move_linear((back[0], back[1], lift), orn, speed=VERTICAL_SPEED / 2)
            arm.move_linear((back[0], back[1], z_safe), orn, speed=VERTICAL_SPEED)
        except MotionError as exc:
            return SkillResult.fail(
                exc.code, f"cannot make the rotate push on {name!r}: {exc.message}", actions=actions, log=log
            )
        world.settle([name], max_steps=round(cfg.settle_max_s / world.time_step))
        after = world.get_pose(name)
        fell = _fell_off(world, spec, name)
        if fell:
            return SkillResult.fail(ErrorCode.object_fell, fell, actions=actions, log=log)
        err = face_error(spec, after.orientation, subgoal.orientation)
        turned = tilt_from(after.orientation, q_start)
        log.append(
            f"attempt {attempt}: stroke {outcome}; the object turned {math.degrees(turned):.0f} deg, "
            f"{math.degrees(err):.0f} deg from the sub-goal's face"
        )
        if err <= tol:
            d = position_error(after, subgoal, planar=True)
            return SkillResult.ok(
                f"{name!r} tipped onto the sub-goal's face ({math.degrees(err):.1f} deg off) in {actions} "
                f"push(es); its centre is {d * 100:.1f} cm from the sub-goal (position is the next step's job)",
                actions=actions,
                log=log,
            )
        if turned > math.radians(45.0):
            return SkillResult.fail(
                ErrorCode.object_fell,
                f"{name!r} went over onto the wrong face: it turned {math.degrees(turned):.0f} deg and rests "
                f"{math.degrees(err):.0f} deg from the sub-goal's face; push more gently or lower",
                actions=actions,
                log=log,
            )
        if outcome == "blocked":
            return SkillResult.fail(
                ErrorCode.push_stalled,
                f"{name!r} did not rotate: the pusher met {cfg.force_limit_n:.0f} N for {cfg.stalled_s:.1f} s and "
                f"it tilted only {math.degrees(turned):.0f} deg; something blocks it from tipping toward "
                f"({u[0]:+.2f}, {u[1]:+.2f})",
                actions=actions,
                log=log,
            )
    pose = world.get_pose(name)
    return SkillResult.fail(
        ErrorCode.push_stalled,
        f"{name!r} was not rotated: after {actions} push(es) it rests "
        f"{math.degrees(face_error(spec, pose.orientation, subgoal.orientation)):.0f} deg from the sub-goal's face "
        "(it slid instead of tipping, or the pusher missed it); raise the friction to the table or push higher",
        actions=actions,
        log=log,
    )


__all__ = ["RotateConfig", "TipPlan", "face_error", "rotate", "tip_plans"]
