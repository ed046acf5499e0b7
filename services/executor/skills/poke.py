"""Poke: one straight fingertip stroke with explicit geometry (the MPPI baseline's action; no sub-goal).

The step's ``params`` are a :class:`~adaptpnp.contracts.rollouts.PokeAction`: start (x, y), heading, length and the
fingertip height. The stroke is the push skill's: the closed fingertips, hand pointing down and moving across its
closing axis (the flat 5.2 cm face, as the twin's pusher box), rise to a safe height, transit above the start,
descend (stopping on contact: ``landed``), stroke at the push speed (ending early when jammed: ``blocked``), back off
5 mm, wait for the object to stop and retract upward. Nothing here knows a target: the caller chose the stroke.

Failures: ``invalid_request``-class problems are refused before anything moves (a missing or bad parameter, a
fingertip height below the table clearance); ``ik_failure`` / ``collision`` / ``out_of_reach`` from the arm;
``object_fell`` when the step's object left the table.
"""

from __future__ import annotations

import numpy as np

from adaptpnp.contracts.common import ErrorCode
from adaptpnp.contracts.rollouts import PokeAction
from adaptpnp.sim.world import World
from services.executor.arm import FINGERTIP_BELOW_TCP_M, TABLE_CLEARANCE_M, Arm, MotionError
from services.executor.skills.base import SkillResult, lowest_point_z
from services.executor.skills.push import PushConfig, PushPlan, execute_push

#: Height above the tallest object (and the stroke) at which the hand transits, metres.
SAFE_MARGIN_M = 0.05


def poke(world: World, arm: Arm, name: str, action: PokeAction, cfg: PushConfig | None = None) -> SkillResult:
    """Carry out one stroke; success when the arm made it (what it did to ``name`` is the caller's to judge)."""
    cfg = cfg or PushConfig()
    top = world.spec.table.height
    if action.tip_z < top + TABLE_CLEARANCE_M:
        return SkillResult.fail(
            ErrorCode.invalid_plan,
            f"the poke's fingertip height z={action.tip_z:.3f} m is below the table top {top:.3f} m plus "
            f"{TABLE_CLEARANCE_M * 1000:.0f} mm clearance; poke higher",
        )
    u = np.array([np.cos(action.heading), np.sin(action.heading)])
    start = np.asarray(action.start, dtype=float)
    end = np.asarray(action.end(), dtype=float)
    plan = PushPlan("poke", start, end, u, start, action.length)
    tallest = max(2 * float(world.get_pose(o).position[2]) - lowest_point_z(world.object_spec(o), world.get_pose(o))
                  for o in world.object_names)  # fmt: skip
    z_push = action.tip_z + FINGERTIP_BELOW_TCP_M
    z_safe = max(tallest, action.tip_z) + SAFE_MARGIN_M + FINGERTIP_BELOW_TCP_M
    try:
        outcome = execute_push(arm, plan, name, z_push, z_safe, cfg)
    except MotionError as exc:
        return SkillResult.fail(exc.code, exc.message)
    pose = world.get_pose(name)
    if lowest_point_z(world.object_spec(name), pose) < top - 0.02:
        x, y, z = pose.position
        return SkillResult.fail(
            ErrorCode.object_fell, f"{name!r} fell off the table: it is at ({x:.3f}, {y:.3f}, {z:.3f})", actions=1
        )
    return SkillResult.ok(f"poke {outcome}", actions=1, log=[f"poke from ({start[0]:.3f}, {start[1]:.3f}): {outcome}"])
