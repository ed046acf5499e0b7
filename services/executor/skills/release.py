"""Release: open the gripper and retract straight up, leaving the object where it is."""

from __future__ import annotations

from adaptpnp.sim.world import World
from services.executor.arm import VERTICAL_SPEED, Arm, MotionError
from services.executor.skills.base import SkillResult

#: How far the hand retracts upward after opening, metres.
RETRACT_M = 0.08


def release(world: World, arm: Arm) -> SkillResult:
    """Open the fingers, let the object settle, and lift the hand ``RETRACT_M``."""
    held = arm.holding
    arm.open_gripper()
    arm.holding = None
    try:
        pos, orn = arm.fk(arm._q_cmd)
        arm.move_linear((pos[0], pos[1], pos[2] + RETRACT_M), orn, speed=VERTICAL_SPEED)
    except MotionError as exc:
        return SkillResult.fail(exc.code, f"opened the gripper but cannot retract: {exc.message}", actions=1)
    if held is not None:
        world.settle([held], max_steps=240)
        return SkillResult.ok(f"released {held!r} and retracted {RETRACT_M * 100:.0f} cm", actions=1)
    return SkillResult.ok("nothing was held; opened the gripper and retracted", actions=1)
