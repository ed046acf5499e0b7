"""Moveto: carry a grasped object to a sub-goal pose: lift, move above it, lower, keep the grasp.

Simple by design (issue 3 adds a real motion planner): the hand stays pointing down and turns
about z by the sub-goal's change of heading, so the sub-goal's roll and pitch are taken as the
object has them in the hand. The object is checked in hand after each leg (``slipped`` when it
dropped, ``not_grasped`` when nothing is held).
"""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.geometry import quat_from_yaw, quat_multiply, rotate, wrap_angle, yaw_of
from adaptpnp.sim.world import World
from services.executor.arm import FINGERTIP_BELOW_TCP_M, VERTICAL_SPEED, Arm, MotionError, top_down_orientation
from services.executor.skills.base import SkillResult, lowest_point_z
from services.executor.skills.grasp import safe_height

#: The object is lowered until its lowest point is this far above where the sub-goal puts it, metres.
PLACE_CLEARANCE_M = 0.005


def _held(arm: Arm, name: str) -> bool:
    left, right = arm.finger_contacts(name)
    return left and right


def moveto(world: World, arm: Arm, name: str, subgoal: Pose) -> SkillResult:
    """Carry the grasped object ``name`` so its centre ends at the sub-goal (heading turned to match)."""
    if arm.holding != name:
        held = f"the gripper holds {arm.holding!r}" if arm.holding else "the gripper holds nothing"
        return SkillResult.fail(ErrorCode.not_grasped, f"cannot move {name!r}: {held}; grasp it first")
    spec = world.object_spec(name)
    pose = world.get_pose(name)
    tcp, tcp_orn = arm.tcp_pose()
    offset = np.asarray(pose.position) - tcp  # object centre relative to the hand, world frame
    dyaw = wrap_angle(yaw_of(subgoal.orientation) - yaw_of(pose.orientation))
    hand_yaw = wrap_angle(yaw_of(tcp_orn) + dyaw)
    # the finger pair is symmetric: turning the hand by pi gives the same grasp, pick the wrist-friendlier one
    goal_center = np.asarray(subgoal.position, dtype=float)
    chosen = arm.hand_yaw_for(hand_yaw, goal_center)
    if abs(wrap_angle(chosen - hand_yaw)) > 1e-6:
        dyaw = wrap_angle(dyaw + math.pi)
        hand_yaw = chosen
    orn = top_down_orientation(hand_yaw)
    new_offset = rotate(quat_from_yaw(dyaw), offset)
    # lowest point of the object at the sub-goal, assuming it turns with the hand
    final_orn = quat_multiply(quat_from_yaw(dyaw), pose.orientation)
    drop = float(subgoal.position[2]) - lowest_point_z(spec, Pose(position=subgoal.position, orientation=final_orn))
    bottom_below_center = float(pose.position[2]) - lowest_point_z(spec, pose)
    carry_bottom = max(safe_height(world, above=0.05), world.spec.table.height + 0.05)
    carry_z = carry_bottom + bottom_below_center - offset[2]
    place_z = float(subgoal.position[2]) + PLACE_CLEARANCE_M - new_offset[2] + max(0.0, drop - bottom_below_center)
    goal_xy = goal_center[:2] - new_offset[:2]
    log: list[str] = []
    try:
        arm.move_linear((tcp[0], tcp[1], max(carry_z, tcp[2])), speed=VERTICAL_SPEED / 2)
        if not _held(arm, name):
            return _slipped(arm, name, "while lifting", log)
        here, _ = arm.fk(arm._q_cmd)
        arm.transit(
            (goal_xy[0], goal_xy[1], here[2]),
            orn,
            min_fingertip_z=min(here[2], carry_z) - FINGERTIP_BELOW_TCP_M - 0.01,
        )
        if not _held(arm, name):
            return _slipped(arm, name, "while carrying", log)
        arm.move_linear((goal_xy[0], goal_xy[1], place_z), orn, speed=0.08)
        arm.wait(0.3)
    except MotionError as exc:
        return SkillResult.fail(exc.code, f"cannot carry {name!r} to the sub-goal: {exc.message}", actions=1, log=log)
    if not _held(arm, name):
        return _slipped(arm, name, "while lowering", log)
    d = float(np.linalg.norm(np.asarray(world.get_pose(name).position) - goal_center))
    log.append(f"carried {name!r}; centre {d * 100:.1f} cm from the sub-goal")
    return SkillResult.ok(f"{name!r} carried to the sub-goal ({d * 100:.1f} cm off), still grasped", actions=1, log=log)


def _slipped(arm: Arm, name: str, when: str, log: list[str]) -> SkillResult:
    arm.holding = None
    return SkillResult.fail(
        ErrorCode.slipped,
        f"{name!r} slipped out of the gripper {when}; grasp it again (a firmer or lower grasp) or push it instead",
        actions=1,
        log=log,
    )
