"""Moveto: carry the grasped object to a sub-goal pose with a collision-free motion plan.

1. **Lift** straight up until the held object is well clear of the table (lift before transit).
2. **Goal.** The hand pose that puts the object at the sub-goal is ``subgoal x grasp^-1`` (the grasp
   transform ``arm.held_in_hand`` recorded by the grasp). Every symmetric equivalent of the sub-goal
   orientation gives the same placed object, so each is tried; the place pose is raised where needed
   so no finger over the table comes within 3 mm of it (a side grasp has a finger under the object:
   the object is then set down tilted about its far bottom edge, least tilt first, see
   :func:`pivot_places`). IK with restarts within the joint limits, for the place pose and a pre-place
   pose above it; of a side grasp's tilts the least one wins from which the release's withdrawal
   (:func:`~services.executor.skills.release.withdrawal_poses`) has joint solutions too: low over the
   far side of the workspace a hand pointing back at the base cannot back out. Place poses whose straight
   descent from the pre-place pose passes a singularity or a joint limit rank after those whose descent
   is clear; when no symmetric equivalent has joints at all, IK is tried again with
   :data:`IK_RETRY_RESTARTS` random restarts before the sub-goal is refused. The cheapest (nearest the
   current joints) of those wins.
3. **Transit.** RRT-Connect in joint space (:class:`~services.executor.motion.MotionPlanner`: arm plus
   the attached object against the table, fixtures and other objects), executed with joint position
   control while the grasp is watched.
4. **Descent** in a straight line to the place pose (a short joint-space move when the line meets a
   singularity).

Failures: ``not_grasped`` (nothing held), ``ik_failure`` / ``out_of_reach`` (no hand pose for the
sub-goal), ``collision`` (start or goal in collision, or no path within the planning budget, with the
reason), ``slipped`` (the object left the fingers on the way).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.scene import ObjectSpec
from adaptpnp.geometry import (
    box_corners,
    pose_invert,
    pose_multiply,
    quat_angle,
    quat_from_axis_angle,
    quat_multiply,
    quat_to_matrix,
    rotate,
)
from adaptpnp.grasping import gripper_boxes
from adaptpnp.sim.world import World
from services.executor.arm import TABLE_CLEARANCE_M, VERTICAL_SPEED, Arm, MotionError
from services.executor.motion import MotionPlanner
from services.executor.skills.base import SkillResult, lowest_point_z, support_clearance
from services.executor.skills.release import withdrawal_poses

#: The object is lowered until its lowest point is this far above where the sub-goal puts it, metres.
PLACE_CLEARANCE_M = 0.005
#: Lift before transit: the held object's lowest point rises at least this far above the table, metres.
LIFT_CLEARANCE_M = 0.06
#: Pre-place pose: this far above the place pose, metres.
PREPLACE_M = 0.06
#: A side grasp whose hand would reach this far below the table at the flat place pose sets the object down tilted.
PIVOT_TRIGGER_M = 0.015
#: Tilts tried for such a place, degrees.
PIVOT_ANGLES_DEG = (30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 65.0)
#: Planning budget of the transit, seconds of wall time.
PLAN_BUDGET_S = 3.0
#: Random IK restarts for the pre-place and the place pose of each symmetric equivalent.
IK_RESTARTS = 5
#: Friction (object times support, as pybullet combines them) at which a tilted object's far edge holds when it
#: falls flat (docs/executor.md: 0.6 held, 0.25 slid).
EDGE_HOLDS_FRICTION = 0.4
#: A descent to the place pose whose straight line fails may turn no joint more than this as a joint move, radians.
MAX_DESCENT_JUMP_RAD = 0.8
#: Added to a place pose's cost when the release could not withdraw the hand from it (ranks it last).
NO_WITHDRAWAL_COST = 100.0
#: Added to a place pose's cost when the straight descent to it from the pre-place pose passes a singularity or a
#: joint limit (it ranks after clear descents; the descent then falls back to a short joint-space move).
NO_DESCENT_COST = 50.0
#: Random IK restarts of the second try, when no symmetric equivalent had joints with :data:`IK_RESTARTS`.
IK_RETRY_RESTARTS = 20


def _held(arm: Arm, name: str) -> bool:
    left, right = arm.finger_contacts(name)
    return left and right


def hand_height_over_support(world: World, arm: Arm, pos: Sequence[float], orn: Sequence[float]) -> float:
    """Where the hand (fingers at the current opening, palm, wrist) stands against what lies under it, as a world z
    over the table: the table top plus the hand's least height above the table or a fixture under it
    (:func:`~services.executor.skills.base.support_clearance`; a target pad counts). +inf over nothing."""
    rot = quat_to_matrix(orn)
    corners = []
    for _, centre, half in gripper_boxes(arm.aperture(), 0.0):
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        corners.append((np.asarray(centre) + signs * np.asarray(half)) @ rot.T + np.asarray(pos, dtype=float))
    return world.spec.table.height + support_clearance(world, np.concatenate(corners))


def pivot_place(
    spec: ObjectSpec,
    obj_pose: tuple[Sequence[float], Sequence[float]],
    inv_grasp: tuple[Sequence[float], Sequence[float]],
    clear: Callable[[Sequence[float], Sequence[float]], bool],
    *,
    about_edge: bool = True,
) -> tuple[tuple[float, float, float], tuple[float, float, float, float]] | None:
    """The first of :func:`pivot_places` (the least tilt ``clear`` accepts), or None."""
    return next(iter(pivot_places(spec, obj_pose, inv_grasp, clear, about_edge=about_edge)), None)


def pivot_places(
    spec: ObjectSpec,
    obj_pose: tuple[Sequence[float], Sequence[float]],
    inv_grasp: tuple[Sequence[float], Sequence[float]],
    clear: Callable[[Sequence[float], Sequence[float]], bool],
    *,
    about_edge: bool = True,
) -> Iterator[tuple[tuple[float, float, float], tuple[float, float, float, float]]]:
    """Hand poses that hold the object over ``obj_pose`` tilted (held side up), its lowest edge just above the table.

    Released there, the object falls flat onto its far edge. Where that edge holds (``about_edge``: the
    support's friction times the object's at least ``EDGE_HOLDS_FRICTION``) the object falls back about it,
    so the tilt is the flat sub-goal pose turned about its far bottom edge; where it slides (friction 0.25)
    the centre drops almost straight down, so the tilt is about the object's centre above the sub-goal
    (docs/executor.md has the landing errors that chose this). Yields, least
    tilt first (``PIVOT_ANGLES_DEG``), every hand pose ``clear`` accepts.
    """
    obj_pos = np.asarray(obj_pose[0], dtype=float)
    hand, _ = pose_multiply(obj_pose, inv_grasp)
    u = obj_pos[:2] - np.asarray(hand[:2])
    if np.linalg.norm(u) < 0.01:
        return
    u = np.array([*(u / np.linalg.norm(u)), 0.0])
    corners = box_corners(obj_pos, obj_pose[1], spec.size)
    bottom = float(corners[:, 2].min())
    # the far bottom edge (or corner): the lowest corners farthest along the hand-to-object direction
    low_corners = corners[corners[:, 2] < bottom + 0.002]
    reach = low_corners @ u
    pivot = low_corners[reach > reach.max() - 0.005].mean(axis=0) if about_edge else obj_pos
    # tilt about the object's own horizontal axis most across the hand direction: it then lands on a full edge
    rot = quat_to_matrix(obj_pose[1])
    horizontal = [rot[:, i] for i in range(3) if abs(rot[2, i]) < 0.3]
    if horizontal:
        axis = max(horizontal, key=lambda v: abs(float(np.cross(u, v)[2])))
        axis = np.array([axis[0], axis[1], 0.0]) / np.linalg.norm(axis[:2])
    else:
        axis = np.cross(u, (0.0, 0.0, 1.0))
    for deg in PIVOT_ANGLES_DEG:
        for sign in (1.0, -1.0):
            q = quat_from_axis_angle(axis, sign * math.radians(deg))
            orn = quat_multiply(q, obj_pose[1])
            pos = pivot + rotate(q, obj_pos - pivot)
            low = float(box_corners(pos, orn, spec.size)[:, 2].min())
            if about_edge and low < bottom - 0.001:
                continue  # turned the other way: the far edge is not what it rests on
            pos = pos + np.array([0.0, 0.0, bottom - low])
            hp, ho = pose_multiply((pos, orn), inv_grasp)
            if hp[2] <= hand[2]:
                continue
            if clear(hp, ho):
                yield hp, ho


def support_friction(world: World, spec: ObjectSpec, subgoal: Pose) -> float:
    """Friction of what the object rests on at the sub-goal: the fixture whose top face is level with the
    object's lowest point there and under its centre, else the table."""
    low = lowest_point_z(spec, subgoal)
    x, y = subgoal.position[0], subgoal.position[1]
    for fixture in world.spec.fixtures:
        corners = box_corners(fixture.pose.position, fixture.pose.orientation, fixture.size)
        top = float(corners[:, 2].max())
        inside = corners[:, 0].min() <= x <= corners[:, 0].max() and corners[:, 1].min() <= y <= corners[:, 1].max()
        if inside and abs(top - low) < 0.005:
            return fixture.friction
    return world.spec.table.friction


def hand_goals(
    world: World, arm: Arm, name: str, subgoal: Pose, *, restarts: int = IK_RESTARTS
) -> list[tuple[float, np.ndarray, tuple, tuple, np.ndarray]]:
    """Feasible ``(cost, q_preplace, place_pose, preplace_pose, q_place)`` for the sub-goal, cheapest first.

    The cost is the joint distance from the current joints to the pre-place pose, plus
    ``NO_WITHDRAWAL_COST`` when the release could not withdraw the hand from the place pose and
    ``NO_DESCENT_COST`` when the straight descent to it passes a singularity or a joint limit.

    Raises :class:`MotionError` with the last IK error when no symmetric equivalent is reachable, with ``restarts``
    random IK restarts nor (a second try) with :data:`IK_RETRY_RESTARTS`.
    """
    spec = world.object_spec(name)
    assert arm.held_in_hand is not None
    inv = pose_invert(arm.held_in_hand)
    out = []
    last: MotionError | None = None
    top = world.spec.table.height
    for g in spec.symmetries():
        obj_orn = quat_multiply(subgoal.orientation, g)
        lowest = lowest_point_z(spec, Pose(position=subgoal.position, orientation=obj_orn))
        lift = max(0.0, top - lowest) + PLACE_CLEARANCE_M
        obj_pos = (subgoal.position[0], subgoal.position[1], subgoal.position[2] + lift)
        pos, orn = pose_multiply((obj_pos, obj_orn), inv)
        low = hand_height_over_support(world, arm, pos, orn)
        need = top + TABLE_CLEARANCE_M + 0.002
        places: list[tuple[tuple, tuple]] = []
        if low < need - PIVOT_TRIGGER_M:
            # the hand hangs below the object (a side grasp): set the object down tilted on its far edge
            def clear(pp: Sequence[float], oo: Sequence[float], floor: float = need) -> bool:
                return hand_height_over_support(world, arm, pp, oo) >= floor

            holds = spec.friction * support_friction(world, spec, subgoal) >= EDGE_HOLDS_FRICTION
            places = list(pivot_places(spec, (obj_pos, obj_orn), inv, clear, about_edge=holds))
        if not places:
            if low < need:
                pos = (pos[0], pos[1], pos[2] + need - low)
            places = [(pos, orn)]
        # the least tilt the arm reaches and can withdraw from; else the least tilt it reaches
        fallback = None
        for pos, orn in places:
            pre = (pos[0], pos[1], pos[2] + PREPLACE_M)
            try:
                q_pre = arm.solve_ik(pre, orn, restarts=restarts)
                q_place = arm.solve_ik(pos, orn, q_seed=q_pre, restarts=restarts)
            except MotionError as exc:
                last = exc
                continue
            cost = float(np.linalg.norm(q_pre - arm._q_cmd)) + (
                0.0 if _clear_descent(arm, q_pre, pos, orn) else NO_DESCENT_COST
            )
            row = (cost, q_pre, (pos, orn), (pre, orn), q_place)
            if _can_withdraw(arm, pos, orn, q_place):
                out.append(row)
                fallback = None
                break
            if fallback is None:
                fallback = (row[0] + NO_WITHDRAWAL_COST, *row[1:])
        if fallback is not None:
            out.append(fallback)
    if not out and restarts < IK_RETRY_RESTARTS:
        return hand_goals(world, arm, name, subgoal, restarts=IK_RETRY_RESTARTS)
    if not out:
        assert last is not None
        raise last
    out.sort(key=lambda row: row[0])
    return out


def _clear_descent(arm: Arm, q_pre: np.ndarray, pos: Sequence[float], orn: Sequence[float]) -> bool:
    """Whether the straight descent from the pre-place joints to the place pose passes no singularity or joint
    limit (checked at waypoints about 3 mm apart; nothing moves)."""
    try:
        arm.linear_path(q_pre, pos, orn, speed=VERTICAL_SPEED)
    except MotionError:
        return False
    return True


def _can_withdraw(arm: Arm, pos: Sequence[float], orn: Sequence[float], q_place: np.ndarray) -> bool:
    """Whether the arm has joint solutions along the release's withdrawal from the place pose (a finger under
    the object: back along the approach, then up; see :func:`~services.executor.skills.release.withdrawal_poses`)."""
    q = q_place
    start = np.asarray(pos, dtype=float)
    for point in withdrawal_poses(pos, orn):
        end = np.asarray(point, dtype=float)
        # the release moves in straight lines (a joint-space fallback may not turn a joint more than 1 rad)
        for t in (0.25, 0.5, 0.75, 1.0):
            nxt = arm.refine_ik(tuple(start + (end - start) * t), orn, q)
            if nxt is None:
                try:
                    nxt = arm.solve_ik(tuple(start + (end - start) * t), orn, q_seed=q, restarts=2)
                except MotionError:
                    return False
                if float(np.max(np.abs(nxt - q))) > 1.0:
                    return False
            q = nxt
        start = end
    return True


def moveto(
    world: World, arm: Arm, name: str, subgoal: Pose, *, seed: int = 0, plan_budget_s: float = PLAN_BUDGET_S
) -> SkillResult:
    """Carry the grasped object ``name`` so that it ends at the sub-goal pose (still grasped)."""
    if arm.holding != name:
        held = f"the gripper holds {arm.holding!r}" if arm.holding else "the gripper holds nothing"
        return SkillResult.fail(ErrorCode.not_grasped, f"cannot move {name!r}: {held}; grasp it first")
    arm.held_in_hand = _observed_in_hand(world, arm, name)
    spec = world.object_spec(name)
    log: list[str] = []
    top = world.spec.table.height
    try:
        goals = hand_goals(world, arm, name, subgoal)
    except MotionError as exc:
        return SkillResult.fail(
            exc.code, f"no hand pose puts {name!r} at the sub-goal: {exc.message}", actions=0, log=log
        )
    try:
        pose = world.get_pose(name)
        rise = max(0.0, top + LIFT_CLEARANCE_M - lowest_point_z(spec, pose))
        here, orn = arm.fk(arm._q_cmd)
        if rise > 0:
            arm.move_linear((here[0], here[1], here[2] + rise), orn, speed=VERTICAL_SPEED / 2)
        if not _held(arm, name):
            return _slipped(arm, name, "while lifting", log)
        poses = world.object_poses()
        planner = MotionPlanner(arm, world.spec, poses, held=name, held_in_hand=arm.held_in_hand)
        path = None
        place = goals[0][2]
        error: MotionError | None = None
        try:
            for k, (_, q_pre, goal_place, _pre, _q) in enumerate(goals[:3]):
                try:
                    path = planner.plan(arm._q_cmd, q_pre, time_budget_s=plan_budget_s, seed=seed + k)
                    place = goal_place
                    break
                except MotionError as exc:
                    error = exc
        finally:
            planner.close()
        if path is None:
            assert error is not None
            return SkillResult.fail(
                error.code, f"cannot carry {name!r} to the sub-goal: {error.message}", actions=1, log=log
            )
        log.append(f"transit: {len(path)} waypoints")
        dropped = {"flag": False}

        def lost() -> bool:
            dropped["flag"] = not _held(arm, name)
            return dropped["flag"]

        arm.follow_joint_path(path[1:], speed=1.0, on_waypoint=lost)
        if dropped["flag"] or not _held(arm, name):
            return _slipped(arm, name, "while carrying", log)
        # the object may have shifted in the fingers on the way: observe it and correct the place pose
        arm.held_in_hand = _observed_in_hand(world, arm, name)
        _, here_orn = arm.fk(arm._q_cmd)
        try:
            again = hand_goals(world, arm, name, subgoal)
            place = min(again, key=lambda row: quat_angle(row[2][1], here_orn))[2]
        except MotionError:
            pass
        try:
            _descend(arm, place, log)
        except MotionError as exc:
            if exc.code is not ErrorCode.ik_failure:
                raise
            # neither descent works from here: back to another place pose's pre-place pose and down from there
            if not _descend_elsewhere(world, arm, name, goals, place, seed, plan_budget_s, log):
                raise
        arm.wait(0.3)
    except MotionError as exc:
        return SkillResult.fail(exc.code, f"cannot carry {name!r} to the sub-goal: {exc.message}", actions=1, log=log)
    if not _held(arm, name):
        return _slipped(arm, name, "while lowering", log)
    now = world.get_pose(name)
    d = float(np.linalg.norm(np.asarray(now.position[:2]) - np.asarray(subgoal.position[:2])))
    err = math.degrees(
        min(quat_angle(quat_multiply(now.orientation, g), subgoal.orientation) for g in spec.symmetries())
    )
    log.append(f"carried {name!r}; centre {d * 100:.1f} cm (in xy) and {err:.1f} deg from the sub-goal")
    return SkillResult.ok(
        f"{name!r} carried to the sub-goal ({d * 100:.1f} cm, {err:.1f} deg off), still grasped", actions=1, log=log
    )


def _descend(arm: Arm, place: tuple, log: list[str]) -> None:
    """Straight down to the place pose, or (the line meets a singularity) the same short descent as a joint move of
    at most :data:`MAX_DESCENT_JUMP_RAD`; raises :class:`MotionError` when neither works."""
    try:
        arm.move_linear(place[0], place[1], speed=0.05)
    except MotionError as exc:
        if exc.code is not ErrorCode.ik_failure:
            raise
        q_place = arm.solve_ik(place[0], place[1], q_seed=arm._q_cmd, restarts=IK_RESTARTS)
        if float(np.max(np.abs(q_place - arm._q_cmd))) > MAX_DESCENT_JUMP_RAD:
            raise
        log.append("descent: joint-space (the straight line meets a singularity)")
        arm.move_joints(q_place, speed=0.3)


def _descend_elsewhere(
    world: World, arm: Arm, name: str, goals: list, failed: tuple, seed: int, budget_s: float, log: list[str]
) -> bool:
    """After the descent to ``failed`` found no way down: transit to the pre-place pose of another place pose (another
    symmetric equivalent or tilt, cheapest first) and descend there. Whether one worked."""
    for k, (_, q_pre, place, _pre, _q) in enumerate(goals):
        if quat_angle(place[1], failed[1]) < math.radians(5.0):
            continue
        planner = MotionPlanner(arm, world.spec, world.object_poses(), held=name, held_in_hand=arm.held_in_hand)
        try:
            path = planner.plan(arm._q_cmd, q_pre, time_budget_s=budget_s, seed=seed + 10 + k)
        except MotionError:
            continue
        finally:
            planner.close()
        arm.follow_joint_path(path[1:], speed=1.0)
        try:
            _descend(arm, place, log)
        except MotionError:
            continue
        log.append("descent: from another place pose's pre-place pose (no way down from the first)")
        return True
    return False


def _observed_in_hand(world: World, arm: Arm, name: str) -> tuple:
    """The object's current pose in the tool-centre-point frame."""
    tcp, tcp_orn = arm.tcp_pose()
    return pose_multiply(pose_invert((tcp, tcp_orn)), world.get_pose(name).as_tuple())


def _slipped(arm: Arm, name: str, when: str, log: list[str]) -> SkillResult:
    arm.holding = None
    arm.held_in_hand = None
    return SkillResult.fail(
        ErrorCode.slipped,
        f"{name!r} slipped out of the gripper {when}; grasp it again (a firmer or lower grasp) or push it instead",
        actions=1,
        log=log,
    )
