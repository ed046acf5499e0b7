"""Placing an object held with a finger under it: the tilt about its far bottom edge and the release's withdrawal."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from adaptpnp.benchmarks import get
from adaptpnp.geometry import box_corners, matrix_to_quat, pose_invert, pose_multiply, quat_from_yaw, quat_to_matrix
from services.executor.arm import top_down_orientation
from services.executor.skills.base import finger_under, support_clearance
from services.executor.skills.moveto import PIVOT_ANGLES_DEG, pivot_places
from services.executor.skills.release import RETRACT_M, WITHDRAW_TRIES_M, withdrawal_poses


def _side_hold(yaw: float):  # type: ignore[no-untyped-def]
    """A card lying flat at ``yaw`` and a hand pointing along its long axis with the fingers closing vertically,
    holding it 2 cm in from its near end: (card spec, flat card pose, inverse grasp, object in hand, long axis,
    hand pose)."""
    spec = get("slope").make_scene(0).object("card")
    length, _, thick = spec.size
    centre = np.array([0.45, -0.30, 0.02 + thick / 2])
    obj = (tuple(centre), quat_from_yaw(yaw))
    along = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    z_h = along  # approach: along the card, toward its far end
    y_h = np.array([0.0, 0.0, 1.0])  # closing axis vertical: one finger under the card
    x_h = np.cross(y_h, z_h)
    hand = (tuple(centre - along * (length / 2 - 0.02)), matrix_to_quat(np.column_stack([x_h, y_h, z_h])))
    in_hand = pose_multiply(pose_invert(hand), obj)
    return spec, obj, pose_invert(in_hand), in_hand, along, hand


@pytest.mark.parametrize("yaw", [0.0, math.radians(25.0), math.radians(-160.0)])
def test_the_tilts_turn_the_flat_pose_about_its_far_bottom_edge_least_tilt_first(yaw: float) -> None:
    spec, obj, inv, in_hand, along, _ = _side_hold(yaw)
    flat = box_corners(obj[0], obj[1], spec.size)
    far = flat[(flat[:, 2] < flat[:, 2].min() + 1e-6) & (flat @ along > (flat @ along).max() - 1e-6)]
    assert len(far) == 2
    places = list(pivot_places(spec, obj, inv, lambda p, o: True))
    assert len(places) == len(PIVOT_ANGLES_DEG)
    tilts = []
    for hand in places:
        pos, orn = pose_multiply(hand, in_hand)
        corners = box_corners(pos, orn, spec.size)
        # the far bottom edge stays where the flat pose has it (the object falls back onto the sub-goal about it)
        for c in far:
            assert float(np.min(np.linalg.norm(corners - c, axis=1))) < 1e-3
        # nothing goes below the flat pose's bottom, and the held (near) end is the raised one
        assert corners[:, 2].min() > flat[:, 2].min() - 1e-6
        assert float(pos[2]) > float(obj[0][2])
        assert hand[0][2] > obj[0][2]
        tilts.append(math.degrees(math.acos(float(np.clip(quat_to_matrix(orn)[2, 2], -1, 1)))))
    assert tilts == pytest.approx(list(PIVOT_ANGLES_DEG), abs=0.5)


def test_the_centre_lands_on_the_sub_goal_only_with_the_edge_pivot() -> None:
    """The old tilt about the centre left the centre over the sub-goal, so a fall about the held far edge landed
    the card (L/2)(1 - cos t) + (h/2) sin t short; the edge pivot puts the tilted centre that far beyond it."""
    spec, obj, inv, in_hand, along, _ = _side_hold(0.0)
    length, _, thick = spec.size
    hand = next(iter(pivot_places(spec, obj, inv, lambda p, o: True)))
    pos, _ = pose_multiply(hand, in_hand)
    t = math.radians(PIVOT_ANGLES_DEG[0])
    ahead = float((np.asarray(pos) - np.asarray(obj[0])) @ along)
    assert ahead == pytest.approx((length / 2) * (1 - math.cos(t)) + (thick / 2) * math.sin(t), abs=1e-3)


def test_withdrawal_is_empty_for_a_top_down_hold_and_drops_backs_out_and_lifts_for_a_finger_under() -> None:
    assert not finger_under(top_down_orientation(0.3))
    assert withdrawal_poses((0.4, 0.0, 0.1), top_down_orientation(0.3)) == []
    *_, along, hand = _side_hold(math.radians(20.0))
    hand_orn = hand[1]
    assert finger_under(hand_orn)
    start = np.array([0.4, -0.3, 0.08])
    drop, out, up = (np.asarray(p) for p in withdrawal_poses(tuple(start), hand_orn))
    assert drop[2] < start[2]
    back = out - drop
    assert back[2] == pytest.approx(0.0, abs=1e-9)
    assert float(np.linalg.norm(back)) == pytest.approx(WITHDRAW_TRIES_M[1])
    assert float(back @ along) < -0.99 * WITHDRAW_TRIES_M[1]  # against the approach, away from the object
    assert up - out == pytest.approx([0.0, 0.0, RETRACT_M])


def test_support_clearance_counts_the_target_pad_under_a_point_and_the_table_elsewhere() -> None:
    spec = get("slope").make_scene(0)
    pad = next(f for f in spec.fixtures if f.name == "pad")
    top = pad.pose.position[2] + pad.size[2] / 2
    world = SimpleNamespace(spec=spec)  # only the scene spec is read
    px, py = pad.pose.position[0], pad.pose.position[1]
    assert support_clearance(world, np.array([[px, py, top + 0.01]])) == pytest.approx(0.01)  # type: ignore[arg-type]
    # a finger 1 cm above the table but over the pad is 1 cm inside the pad
    assert support_clearance(world, np.array([[px, py, 0.01]])) == pytest.approx(0.01 - top)  # type: ignore[arg-type]
    # beside the pad the table is what lies under it; the least clearance of several points counts
    beside = [px, py + pad.size[1] / 2 + 0.05, 0.03]
    assert support_clearance(world, np.array([beside])) == pytest.approx(0.03)  # type: ignore[arg-type]
    assert support_clearance(world, np.array([beside, [px, py, top + 0.004]])) == pytest.approx(0.004)  # type: ignore[arg-type]
    t = spec.table
    off = [t.center[0] + t.size[0], t.center[1], 0.0]
    assert support_clearance(world, np.array([off])) == math.inf  # type: ignore[arg-type]
