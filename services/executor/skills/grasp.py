"""Grasp: a top-down parallel-jaw grasp across the object's narrowest horizontal extent.

Simple by design (issue 3 replaces the candidate choice with an antipodal grasp planner): the
closing axis is the footprint's narrowest direction; when that width exceeds the gripper's
aperture minus a margin there is no grasp and the skill says so with both numbers
(``no_grasp_found``). Otherwise it approaches from above with the gripper open, descends,
closes, lifts a little and checks that both fingers still touch the object and that it rose
with the hand (``not_grasped`` when the fingers closed on nothing, ``slipped`` when the object
stayed behind).
"""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.contracts.common import ErrorCode
from adaptpnp.sim.world import World
from services.executor.arm import (
    FINGERTIP_BELOW_TCP_M,
    MAX_APERTURE_M,
    VERTICAL_SPEED,
    Arm,
    MotionError,
    top_down_orientation,
)
from services.executor.skills.base import SkillResult, lowest_point_z
from services.executor.skills.planar import edges, footprint

#: Clearance the open fingers need on each side of the object, metres (total margin is twice this).
DEFAULT_MARGIN_M = 0.01
#: How far the grasp lifts the object to check it holds, metres.
CHECK_LIFT_M = 0.04


def narrowest_width(hull: np.ndarray) -> tuple[float, np.ndarray]:
    """Minimum width of a convex outline and the unit direction it is measured along (rotating calipers)."""
    best, best_n = math.inf, np.array([1.0, 0.0])
    for _, _, n in edges(hull):
        proj = hull @ n
        w = float(proj.max() - proj.min())
        if w < best:
            best, best_n = w, n
    return best, best_n


def object_top(world: World, name: str) -> float:
    """World z of the object's highest point."""
    pose = world.get_pose(name)
    return 2 * float(pose.position[2]) - lowest_point_z(world.object_spec(name), pose)


def safe_height(world: World, *, above: float = 0.05) -> float:
    """Fingertip height that clears every movable object by ``above``."""
    return max(object_top(world, o) for o in world.object_names) + above


def grasp(
    world: World,
    arm: Arm,
    name: str,
    *,
    margin_m: float = 2 * DEFAULT_MARGIN_M,
    lift_m: float = CHECK_LIFT_M,
) -> SkillResult:
    """Grasp object ``name`` from above and lift it ``lift_m`` to check the grasp holds."""
    if arm.holding == name:
        return SkillResult.ok(f"{name!r} is already in the gripper")
    if arm.holding is not None:
        return SkillResult.fail(
            ErrorCode.not_grasped, f"the gripper holds {arm.holding!r}; release it before grasping {name!r}"
        )
    spec = world.object_spec(name)
    pose = world.get_pose(name)
    hull = footprint(spec, pose)
    width, axis = narrowest_width(hull)
    usable = MAX_APERTURE_M - margin_m
    if width > usable:
        return SkillResult.fail(
            ErrorCode.no_grasp_found,
            f"no top-down grasp of {name!r}: its narrowest horizontal extent is {width * 100:.1f} cm but the "
            f"gripper opens {MAX_APERTURE_M * 100:.1f} cm (usable {usable * 100:.1f} cm with a "
            f"{margin_m * 100:.1f} cm margin); make it graspable first, e.g. push it so part of it overhangs "
            "a table edge, or tip it onto a narrower side",
        )
    log = [f"closing across the narrowest extent, {width * 100:.1f} cm"]
    center = np.asarray(pose.position, dtype=float)
    yaw = arm.hand_yaw_for(math.atan2(axis[1], axis[0]) + math.pi / 2, center)
    orn = top_down_orientation(yaw)
    top = object_top(world, name)
    table = world.spec.table.height
    tip_grasp = max(table + 0.008, top - 0.035, lowest_point_z(spec, pose) + 0.005)
    tip_safe = safe_height(world)
    z_above = tip_safe + FINGERTIP_BELOW_TCP_M
    z_grasp = tip_grasp + FINGERTIP_BELOW_TCP_M
    start_z = float(pose.position[2])
    try:
        arm.ensure_ready()
        pos, _ = arm.fk(arm._q_cmd)
        if pos[2] < z_above - 0.005:
            arm.move_linear((pos[0], pos[1], z_above), speed=VERTICAL_SPEED)
        arm.open_gripper()
        arm.transit((center[0], center[1], z_above), orn, min_fingertip_z=tip_safe - 0.01)
        arm.move_linear((center[0], center[1], z_grasp), orn, speed=0.1)
        aperture = arm.close_gripper()
        left, right = arm.finger_contacts(name)
        if aperture < 0.003 or not (left and right):
            arm.open_gripper()
            arm.move_linear((center[0], center[1], z_above), orn, speed=VERTICAL_SPEED)
            return SkillResult.fail(
                ErrorCode.not_grasped,
                f"the fingers closed to {aperture * 100:.1f} cm without holding {name!r} "
                f"(left finger {'touching' if left else 'free'}, right {'touching' if right else 'free'}); "
                "the object may have moved while the gripper approached",
                actions=1,
                log=log,
            )
        arm.move_linear((center[0], center[1], z_grasp + lift_m), orn, speed=0.08)
        arm.wait(0.3)
    except MotionError as exc:
        return SkillResult.fail(exc.code, f"cannot grasp {name!r}: {exc.message}", actions=1, log=log)
    left, right = arm.finger_contacts(name)
    rose = float(world.get_pose(name).position[2]) - start_z
    if not (left and right) or rose < 0.6 * lift_m:
        return SkillResult.fail(
            ErrorCode.slipped,
            f"{name!r} slipped out of the gripper while lifting (it rose {rose * 100:.1f} cm of {lift_m * 100:.1f} cm)",
            actions=1,
            log=log,
        )
    arm.holding = name
    log.append(f"lifted {rose * 100:.1f} cm with an opening of {arm.aperture() * 100:.1f} cm")
    return SkillResult.ok(f"{name!r} grasped and lifted {rose * 100:.1f} cm", actions=1, log=log)
