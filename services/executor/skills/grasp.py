"""Grasp: execute the best grasp of the antipodal grasp planner (:mod:`adaptpnp.grasping`).

The planner returns ranked grasps (tool-centre-point pose, opening, approach direction) that are
antipodal, fit the 8 cm aperture, keep a gripper proxy clear of the table, the fixtures and the other
objects, and have an IK solution; or ``no_grasp_found`` with the filter that removed them.

Execution of a grasp: a collision-free motion (RRT-Connect, :mod:`services.executor.motion`) to a
point above the pre-grasp pose, a straight descent to the pre-grasp pose 8 cm back along the
approach, the fingers opened to the grasp width plus clearance, a slow straight approach, closing
with the grip force (30 N per finger by default, within the fingers' 20-40 N), and a small lift:
straight up, or with a finger under the object up and back along the approach
(:func:`~services.executor.skills.base.lift_direction`). The grasp is verified: both fingers touch
the object (``not_grasped`` otherwise) and it rose at least 60% of the hand's rise (``slipped``
otherwise). The object's pose in the hand frame is kept on the arm (``arm.held_in_hand``) for
moveto.

Approaches that adapt: the planner's IK filter keeps only grasps whose approach the arm can take in
straight lines (above the pre-grasp, down to it, in along the approach) without passing a singularity or a
joint limit, as planned or with the wrist turned half a turn about the approach (the fingers swapped: the
same grasp for a parallel gripper, other joints), so when the straight approach of one direction fails the
planner goes on to other approach directions. Before moving, each grasp's approach is planned in full
(:func:`plan_approach`: from the grasp's joints back along the approach, then forward as executed), first as
planned, then wrist-turned; when neither works, or a motion fails before contact, the next grasp is tried.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from adaptpnp.contracts.common import ErrorCode
from adaptpnp.geometry import pose_invert, pose_multiply, quat_multiply, quat_to_matrix
from adaptpnp.grasping import Grasp, GraspConfig, plan_grasps
from adaptpnp.sim.world import World
from services.executor.arm import READY_JOINTS, VERTICAL_SPEED, Arm, MotionError
from services.executor.motion import MotionPlanner
from services.executor.skills.base import SkillResult, lift_direction, lowest_point_z

#: How far the grasp lifts the object to check it holds, metres.
CHECK_LIFT_M = 0.03
#: Approach speed for the last centimetres, m/s.
APPROACH_SPEED = 0.05
#: Grasps tried (in rank order) when the motion to one fails before contact.
MAX_ATTEMPTS = 4
#: The hand turned half a turn about its approach axis (z): the fingers swap sides, the grasp is the same.
WRIST_TURN = (0.0, 0.0, 1.0, 0.0)
#: Speed whose waypoints the planner's IK filter checks the approach at (about 1 cm apart), m/s.
CHECK_SPEED = 0.6
#: The transit ends this far above the pre-grasp pose or the objects' tops, whichever is higher, metres.
ABOVE_CLEARANCE_M = 0.13


def object_top(world: World, name: str) -> float:
    """World z of the object's highest point."""
    pose = world.get_pose(name)
    return 2 * float(pose.position[2]) - lowest_point_z(world.object_spec(name), pose)


def safe_height(world: World, *, above: float = 0.05) -> float:
    """Fingertip height that clears every movable object by ``above``."""
    return max(object_top(world, o) for o in world.object_names) + above


def wrist_turns(orn: tuple[float, float, float, float]) -> list[tuple[float, float, float, float]]:
    """The hand orientations that make the same parallel-jaw grasp: as given, and turned half a turn about the
    approach axis (the fingers swapped)."""
    return [tuple(orn), quat_multiply(orn, WRIST_TURN)]  # type: ignore[list-item]


def _approach_joints(
    arm: Arm, pos: Any, orn: Any, pre: Any, above: Any, q_grasp: np.ndarray, *, opening: float | None = None
) -> np.ndarray:
    """Joints above the pre-grasp pose from which the straight approach (down to the pre-grasp pose, in along the
    approach) reaches the grasp: walked back from ``q_grasp`` (so the branch is the grasp's), then, with the
    fingers' ``opening`` known, forward as the skill moves (without it, waypoints about 1 cm apart and no forward
    pass: the planner's filter). Raises :class:`MotionError` when a line passes a singularity or a joint limit, or
    the fingertips at the grasp come under the arm's table clearance."""
    speed = VERTICAL_SPEED if opening is not None else CHECK_SPEED
    back = arm.linear_path(q_grasp, pre, orn, speed=speed)
    back += arm.linear_path(back[-1], above, orn, speed=speed)
    q_above = back[-1]
    if opening is not None:
        down = arm.linear_path(q_above, pre, orn, speed=VERTICAL_SPEED)
        arm.linear_path(down[-1], pos, orn, speed=APPROACH_SPEED, aperture=opening)
    return q_above


def plan_for(world: World, arm: Arm, name: str, *, config: GraspConfig | None = None, seed: int = 0):
    """Run the grasp planner on the world's current state with the arm's IK as the feasibility filter.

    A grasp passes the filter when, as planned or wrist-turned (:func:`wrist_turns`), it has joints within the
    limits and a straight approach the arm can take (:func:`_approach_joints`, checked at waypoints about 1 cm
    apart); so a direction whose approach meets a singularity gives way to the planner's next direction.
    """
    ready = np.asarray(READY_JOINTS, dtype=float)
    cfg = config or GraspConfig()
    floor = safe_height(world, above=0.08) + 0.05

    def ik(pos: Any, orn: Any) -> np.ndarray:
        approach = quat_to_matrix(orn)[:, 2]
        pre = np.asarray(pos, dtype=float) - cfg.pregrasp_m * approach
        above = (float(pre[0]), float(pre[1]), max(floor, float(pre[2])))
        error: MotionError | None = None
        for o in wrist_turns(orn):
            try:
                q = arm.solve_ik(pos, o, q_seed=READY_JOINTS, restarts=6)
            except MotionError as exc:
                error = error if error is not None and error.code is ErrorCode.out_of_reach else exc
                continue
            try:
                _approach_joints(arm, pos, o, pre, above, q)
            except MotionError as exc:
                error = MotionError(ErrorCode.ik_failure, f"the straight approach fails: {exc.message}")
                continue
            return q
        assert error is not None
        raise error

    return plan_grasps(
        world.spec,
        name,
        world.object_poses(),
        ik=ik,
        ik_cost=lambda q: float(np.linalg.norm(q - ready)),
        config=cfg,
        seed=seed,
    )


@dataclass(frozen=True)
class Approach:
    """A grasp (in the wrist turn whose approach works) and the joints above its pre-grasp pose to go to."""

    grasp: Grasp
    above: tuple[float, float, float]
    q_above: np.ndarray
    turned: bool


def plan_approach(world: World, arm: Arm, g: Grasp, cfg: GraspConfig, opening: float) -> Approach:
    """The grasp's approach from where the arm is, as planned or wrist-turned (the first that works), with the
    fingers opened to ``opening``.

    Nothing moves. Raises :class:`MotionError` (the last error) when neither turn has joints at the grasp and a
    straight approach free of singularities and joint limits that keeps the fingertips above the table clearance.
    """
    pre = g.pregrasp(cfg.pregrasp_m)
    tcp, _ = arm.fk(arm._q_cmd)
    high = max(safe_height(world, above=0.08) + 0.05, pre[2], float(tcp[2]))
    above = (float(pre[0]), float(pre[1]), float(high))
    error: MotionError | None = None
    for k, orn in enumerate(wrist_turns(g.orientation)):
        seed = np.asarray(g.joints) if g.joints and k == 0 else None
        try:
            q_grasp = arm.solve_ik(g.position, orn, q_seed=seed, restarts=6)
            q_above = _approach_joints(arm, g.position, orn, pre, above, q_grasp, opening=opening)
        except MotionError as exc:
            error = exc
            continue
        turned = replace(g, orientation=orn, joints=tuple(float(v) for v in q_grasp))
        return Approach(turned, above, q_above, k > 0)
    assert error is not None
    raise error


def _go_to_pregrasp(world: World, arm: Arm, a: Approach, cfg: GraspConfig, seed: int) -> None:
    """Collision-free motion to the approach's joints above the pre-grasp pose, then straight down to it."""
    g = a.grasp
    tcp, orn = arm.fk(arm._q_cmd)
    high = a.above[2]
    if tcp[2] < high - 0.01:
        arm.move_linear((tcp[0], tcp[1], high), orn, speed=VERTICAL_SPEED)
    arm.ensure_ready()
    planner = MotionPlanner(arm, world.spec, world.object_poses(), margin_m=0.01)
    try:
        path = planner.plan(arm._q_cmd, a.q_above, time_budget_s=2.0, seed=seed)
    finally:
        planner.close()
    arm.follow_joint_path(path[1:])
    arm.move_linear(g.pregrasp(cfg.pregrasp_m), g.orientation, speed=VERTICAL_SPEED)


def grasp(
    world: World,
    arm: Arm,
    name: str,
    *,
    lift_m: float = CHECK_LIFT_M,
    config: GraspConfig | None = None,
    seed: int = 0,
) -> SkillResult:
    """Plan antipodal grasps of object ``name``, execute the best, lift ``lift_m`` and verify the hold."""
    if arm.holding == name:
        return SkillResult.ok(f"{name!r} is already in the gripper")
    if arm.holding is not None:
        return SkillResult.fail(
            ErrorCode.not_grasped, f"the gripper holds {arm.holding!r}; release it before grasping {name!r}"
        )
    cfg = config or GraspConfig()
    result = plan_for(world, arm, name, config=cfg, seed=seed)
    counts = ", ".join(f"{k} {v}" for k, v in result.counts.items())
    log = [f"grasp planner: {counts}"]
    if not result.found:
        return SkillResult.fail(
            result.code or ErrorCode.no_grasp_found, f"no grasp of {name!r}: {result.reason}", log=log
        )
    errors: list[str] = []
    for attempt, g in enumerate(result.grasps[:MAX_ATTEMPTS]):
        log.append(
            f"grasp {attempt}: {g.kind} approach ({g.approach[0]:.2f}, {g.approach[1]:.2f}, {g.approach[2]:.2f}), "
            f"width {g.width * 100:.1f} cm, {g.com_distance * 100:.1f} cm from the centre of mass"
        )
        opening = min(g.width + 2 * cfg.clearance_m + 0.004, 0.08)
        try:
            # the planner's proxy may clear the table by its 2 mm margin where the arm refuses fingertips under its
            # 3 mm clearance: such a grasp would fail on the way down, so the next one is tried instead
            arm.check_height(g.position, g.orientation, aperture=opening)
            approach = plan_approach(world, arm, g, cfg, opening)
            if approach.turned:
                log.append("  the straight approach fails as planned; the wrist turned half a turn takes it")
            g = approach.grasp
            if arm.aperture() < g.width + 2 * cfg.clearance_m:
                # open above the objects, before any approach
                arm.set_aperture(opening)
            _go_to_pregrasp(world, arm, approach, cfg, seed + attempt)
            arm.set_aperture(opening)
        except MotionError as exc:
            errors.append(exc.message)
            log.append(f"  cannot reach the pre-grasp pose or descend to the grasp: {exc.message}")
            continue
        return _close_and_lift(world, arm, name, g, lift_m, attempt + 1, log)
    code = ErrorCode.collision if errors else ErrorCode.no_grasp_found
    return SkillResult.fail(
        code,
        f"none of the {min(len(result.grasps), MAX_ATTEMPTS)} best grasps of {name!r} could be approached: "
        + "; ".join(errors),
        actions=1,
        log=log,
    )


def _close_and_lift(world: World, arm: Arm, name: str, g: Grasp, lift_m: float, actions: int, log: list[str]):
    start_z = float(world.get_pose(name).position[2])
    try:
        arm.move_linear(g.position, g.orientation, speed=APPROACH_SPEED)
        aperture = arm.close_gripper()
        left, right = arm.finger_contacts(name)
        if aperture < 0.003 or not (left and right):
            arm.set_aperture(min(g.width + 0.02, 0.08))
            arm.move_linear(g.pregrasp(0.06), g.orientation, speed=VERTICAL_SPEED)
            return SkillResult.fail(
                ErrorCode.not_grasped,
                f"the fingers closed to {aperture * 100:.1f} cm without holding {name!r} "
                f"(left finger {'touching' if left else 'free'}, right {'touching' if right else 'free'}); "
                "the object may have moved while the gripper approached",
                actions=actions,
                log=log,
            )
        here, orn = arm.fk(arm._q_cmd)
        # off its support: straight up, or up and back along the approach for a finger under it (lift_direction)
        lift = lift_direction(orn)
        arm.move_linear(tuple(np.asarray(here) + lift_m * lift), orn, speed=0.05)
        arm.wait(0.3)
    except MotionError as exc:
        return SkillResult.fail(exc.code, f"cannot grasp {name!r}: {exc.message}", actions=actions, log=log)
    left, right = arm.finger_contacts(name)
    rose = float(world.get_pose(name).position[2]) - start_z
    lift_m = lift_m * float(lift[2])  # the height the hand rose
    if not (left and right) or rose < 0.6 * lift_m:
        return SkillResult.fail(
            ErrorCode.slipped,
            f"{name!r} slipped out of the gripper while lifting (it rose {rose * 100:.1f} cm of {lift_m * 100:.1f} cm)",
            actions=actions,
            log=log,
        )
    arm.holding = name
    tcp, tcp_orn = arm.tcp_pose()
    obj = world.get_pose(name)
    arm.held_in_hand = pose_multiply(pose_invert((tcp, tcp_orn)), obj.as_tuple())
    log.append(f"lifted {rose * 100:.1f} cm with an opening of {arm.aperture() * 100:.1f} cm")
    return SkillResult.ok(
        f"{name!r} grasped ({g.kind}, {math.degrees(math.acos(max(-1.0, min(1.0, -g.approach[2])))):.0f} deg from "
        f"top-down) and lifted {rose * 100:.1f} cm",
        actions=actions,
        log=log,
    )
