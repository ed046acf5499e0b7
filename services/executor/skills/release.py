"""Release: open the gripper, back the hand away from the object, retract up, and check the object rests.

For a top-down grasp the hand opens and lifts straight up. When a finger is under the object (a side
grasp: the closing axis more than 30 degrees from horizontal, or tilted, as moveto sets such objects down
tilted on their far edge), the fingers open gradually (``OPEN_SPEED``; the hand rising first if the lower finger
would reach the table),
the lower finger drops away from the object's underside as far as the table allows, and the hand
withdraws horizontally back along its approach, briskly, before lifting.
The object is then left to settle: ``object_fell`` when it ends off the table (its lowest point well
below the table top).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from adaptpnp.contracts.common import ErrorCode
from adaptpnp.geometry import quat_to_matrix
from adaptpnp.sim.world import World
from services.executor.arm import MAX_APERTURE_M, TABLE_CLEARANCE_M, VERTICAL_SPEED, Arm, MotionError
from services.executor.skills.base import SkillResult, finger_under, lowest_point_z, support_clearance

#: How far the hand retracts upward after opening, metres.
RETRACT_M = 0.08
#: How far a side grasp backs off along its approach before lifting, metres (shorter tries when the arm cannot).
WITHDRAW_TRIES_M = (0.07, 0.05, 0.035, 0.025, 0.018)
#: How far the lower finger of a side grasp drops away from the object's underside before withdrawing, metres.
DROP_M = 0.025
#: Speed of that withdrawal, m/s.
WITHDRAW_SPEED = 0.25
#: Speed at which the fingers of a finger-under hold open (total opening, m/s): let go at once, the fingers
#: spring apart within 0.08 s and flick a pinched card 1-2 cm up and away (Slope seeds 2 and 4, docs/executor.md).
OPEN_SPEED = 0.1


def _move(
    arm: Arm,
    pos: np.ndarray | tuple,
    orn: tuple,
    speed: float,
    *,
    tol_m: float = 0.002,
    tol_rad: float = math.radians(2.0),
    max_jump_rad: float = 1.0,
) -> None:
    """A straight move; where the straight line meets a singularity, a short joint-space move to the same pose
    (within ``tol_m`` / ``tol_rad``; no joint may turn more than ``max_jump_rad``)."""
    try:
        arm.move_linear(tuple(pos), orn, speed=speed)
    except MotionError as exc:
        if exc.code is not ErrorCode.ik_failure:
            raise
        q = arm.solve_ik(tuple(pos), orn, q_seed=arm._q_cmd, restarts=4, tol_m=tol_m, tol_rad=tol_rad)
        jump = float(np.max(np.abs(q - arm._q_cmd)))
        if jump > max_jump_rad:
            raise
        arm.move_joints(q, speed=0.5)


def withdrawal_poses(pos: Sequence[float], orn: Sequence[float]) -> list[tuple[float, float, float]]:
    """Tool-centre-point positions a release from a finger-under hold at ``(pos, orn)`` passes through.

    The nominal path at the hand's orientation: the lower finger's drop away from the object's underside
    (``DROP_M`` along the closing axis), back along the approach by the middle withdrawal distance, then up by
    the retract distance. Empty for a top-down hold (it lifts straight up). moveto prefers place poses whose
    withdrawal the arm can follow: low over the far side of the workspace a hand pointing back toward the
    base has no joint solution a few centimetres further out.
    """
    if not finger_under(orn):
        return []
    rot = quat_to_matrix(orn)
    down = rot[:, 1] if rot[2, 1] < 0 else -rot[:, 1]
    flat = np.array([rot[0, 2], rot[1, 2], 0.0])
    flat /= max(float(np.linalg.norm(flat)), 1e-9)
    drop = np.asarray(pos, dtype=float) + DROP_M * down
    out = drop - WITHDRAW_TRIES_M[1] * flat
    up = out + np.array([0.0, 0.0, RETRACT_M])
    return [tuple(float(v) for v in q) for q in (drop, out, up)]  # type: ignore[misc]


def _open_gently(arm: Arm, speed: float = OPEN_SPEED) -> None:
    """Open the fingers fully at ``speed`` (total opening, m/s): the finger target moves in small steps, so the
    pinch eases off and the object is let down rather than flicked by fingers springing apart."""
    start = arm.aperture()
    dt = 4 * arm.world.time_step
    n = max(1, math.ceil((MAX_APERTURE_M - start) / (speed * dt)))
    for k in range(1, n + 1):
        arm._finger_target = (start + (MAX_APERTURE_M - start) * k / n) / 2
        arm.wait(dt)


def _retract(arm: Arm, orn: tuple) -> None:
    """Lift the opened hand clear: straight up, else back along its approach axis, else a shorter way up.

    Low over the far side of the workspace (a target pad at y = -0.3 m) straight up has no joint solution
    within the limits while backing out along the hand's own axis does; the last error is raised if none works.
    """
    here, _ = arm.fk(arm._q_cmd)
    back = -quat_to_matrix(orn)[:, 2]  # the hand's approach axis points along its z; back out against it
    options = [
        (here[0], here[1], here[2] + RETRACT_M),
        tuple(np.asarray(here) + back * RETRACT_M),
        (here[0], here[1], here[2] + RETRACT_M / 2),
    ]
    error: MotionError | None = None
    for goal in options:
        if goal[2] < here[2] - 1e-6:
            continue  # never down toward the object
        try:
            # a retract only has to get clear: the joint-space fallback may end up to 2 cm / 10 degrees off
            _move(arm, goal, orn, VERTICAL_SPEED, tol_m=0.02, tol_rad=math.radians(10.0), max_jump_rad=1.2)
            return
        except MotionError as exc:
            error = exc
    assert error is not None
    raise error


def release(world: World, arm: Arm) -> SkillResult:
    """Open the fingers, let the object settle, withdraw and lift the hand."""
    held = arm.holding
    arm.holding = None
    arm.held_in_hand = None
    note = ""
    try:
        pos, orn = arm.fk(arm._q_cmd)
        rot = quat_to_matrix(orn)
        if finger_under(orn):
            # open as wide as the lower finger's room above the table allows, rising to make room if needed
            # (the room is above whatever lies under the fingers: a lower finger opening onto a 2 cm target pad
            # met it, both fingers stayed on the card and the withdrawal dragged it 5-12 cm)
            room = support_clearance(world, arm.finger_corners(pos, orn)) - (TABLE_CLEARANCE_M + 0.002)
            travel = (MAX_APERTURE_M - arm.aperture()) / 2 * abs(float(rot[2, 1]))
            rise = max(0.0, travel - room)
            if rise > 0:
                arm.move_linear((pos[0], pos[1], pos[2] + rise), orn, speed=0.03)
            _open_gently(arm)
            arm.wait(0.2)
            # drop the lower finger away from the object's underside as far as the table allows, then pull
            # it out horizontally and briskly (a slow drag turns the object resting on it)
            here = np.asarray(arm.fk(arm._q_cmd)[0])
            down = rot[:, 1] if rot[2, 1] < 0 else -rot[:, 1]
            room = support_clearance(world, arm.finger_corners(here, orn)) - 0.006
            if room > 0.002 and down[2] < -0.1:
                here = here + down * min(room / -down[2], DROP_M)
                _move(arm, here, orn, 0.05)
            flat = np.array([rot[0, 2], rot[1, 2], 0.0])
            flat /= max(float(np.linalg.norm(flat)), 1e-9)
            for k, dist in enumerate(WITHDRAW_TRIES_M):
                try:
                    # the shorter tries accept a joint-space fallback up to 1 cm off (far out over a target pad the
                    # straight line has no solution within 2 mm)
                    loose = k >= len(WITHDRAW_TRIES_M) - 3
                    _move(
                        arm,
                        here - dist * flat,
                        orn,
                        WITHDRAW_SPEED,
                        tol_m=0.01 if loose else 0.002,
                        max_jump_rad=1.2 if loose else 1.0,
                    )
                    break
                except MotionError:
                    if k == len(WITHDRAW_TRIES_M) - 1:
                        raise
        else:
            arm.open_gripper()
        _retract(arm, orn)
    except MotionError as exc:
        # the fingers are open; if they are clear of the object it has been released, just not retracted
        if held is None or any(arm.finger_contacts(held)):
            return SkillResult.fail(exc.code, f"opened the gripper but cannot retract: {exc.message}", actions=1)
        note = f"; the hand could not retract all the way ({exc.message})"
    if held is None:
        return SkillResult.ok("nothing was held; opened the gripper and retracted", actions=1)
    world.settle([held], max_steps=360)
    pose = world.get_pose(held)
    top = world.spec.table.height
    low = lowest_point_z(world.object_spec(held), pose)
    if low < top - 0.02:
        x, y, z = pose.position
        return SkillResult.fail(
            ErrorCode.object_fell,
            f"{held!r} fell after release: it is at ({x:.3f}, {y:.3f}, {z:.3f}), {(top - low) * 100:.0f} cm below "
            "the table top; place it fully on the table",
            actions=1,
        )
    return SkillResult.ok(
        f"released {held!r}; it rests at its lowest point {(low - top) * 1000:.0f} mm above the table{note}", actions=1
    )
