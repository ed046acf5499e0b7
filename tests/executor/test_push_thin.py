"""Thin objects pushed edge-on: the push aims with where the fingertips really are (the finger collision mesh),
not the arm's box model of the fingers, which reaches 3.25 mm deeper; a 5-7 mm card is then met by the fingertips
instead of passing under them."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from adaptpnp.benchmarks import edge
from adaptpnp.panda import FINGERTIP_BELOW_TCP_M, FINGERTIP_CONTACT_BELOW_TCP_M
from services.executor.arm import top_down_orientation
from services.executor.skills import push
from services.executor.skills.base import orientation_error, position_error
from services.executor.skills.push import push_heights
from tests.benchmarks.test_edge_task import thin_card_scene
from tests.executor.executor_scenes import box_scene, world_and_arm


def test_contact_with_the_fingertips_begins_where_the_constant_says() -> None:
    """Closest distance from the fingers of a hand pointing down to the table, at generated places and headings."""
    rng = np.random.default_rng(0x71B)
    world, arm = world_and_arm(box_scene(0), 0)
    try:
        arm.ensure_ready()
        arm.close_gripper(seconds=0.5)
        for _ in range(3):
            x, y, yaw = float(rng.uniform(0.4, 0.6)), float(rng.uniform(0.2, 0.3)), float(rng.uniform(-1.0, 1.0))
            tcp_z = float(rng.uniform(0.014, 0.02))
            orn = top_down_orientation(yaw)
            arm.move_linear((x, y, 0.08), orn)
            arm.move_linear((x, y, tcp_z), orn, speed=0.05)
            here = float(arm.tcp_pose()[0][2])
            for link in arm.finger_links:
                pts = p.getClosestPoints(
                    arm.robot_id, world.table_id, 0.05, linkIndexA=link, physicsClientId=arm.client
                )
                depth = here - world.spec.table.height - min(c[8] for c in pts)
                assert depth == pytest.approx(FINGERTIP_CONTACT_BELOW_TCP_M, abs=2e-4), (x, y, yaw)
            # the height check with mesh_tips judges the same fingertips; the box model stays 3.25 mm deeper
            pos, q = arm.tcp_pose()
            real = arm.lowest_fingertip_over_table(pos, q, mesh_tips=True)
            model = arm.lowest_fingertip_over_table(pos, q)
            assert real - model == pytest.approx(FINGERTIP_BELOW_TCP_M - FINGERTIP_CONTACT_BELOW_TCP_M, abs=1e-4)
            assert real == pytest.approx(here - FINGERTIP_CONTACT_BELOW_TCP_M, abs=1e-4)
    finally:
        arm.close()
        world.close()


@pytest.mark.parametrize("seed", range(2))
def test_a_card_5_to_7_mm_thick_is_pushed_over_the_edge(seed: int) -> None:
    """The Edge push to the overhang (1 cm / 8 deg) with a card of a thickness drawn from the seed. Before the
    fingertips aimed with the box model: commanded 3.5 mm above the table they were 6.75 mm up, 0/3 push_stalled."""
    thickness = float(np.random.default_rng([seed, 0x7C1E]).uniform(0.005, 0.007))
    spec = thin_card_scene(300 + seed, thickness)
    goal = edge.overhang_subgoal(spec)
    world, arm = world_and_arm(spec, seed)
    try:
        z_push, _ = push_heights(world, "card")
        tip = z_push - FINGERTIP_CONTACT_BELOW_TCP_M - world.spec.table.height
        assert tip < thickness - 0.001, "at least a millimetre of the card's edge meets the fingertips"
        result = push(world, arm, "card", goal, position_tolerance_m=0.01, orientation_tolerance_deg=8.0, seed=seed)
        pose = world.get_pose("card")
        d = position_error(pose, goal, planar=True)
        e = math.degrees(orientation_error(spec.object("card"), pose, goal))
        assert result.success, f"{thickness * 1000:.1f} mm card: {result.message}"
        assert d <= 0.01 + 1e-9 and e <= 8.0 + 1e-9, (d, e)
    finally:
        arm.close()
        world.close()
