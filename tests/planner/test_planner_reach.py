"""Reach decides every place the offline planner picks: fixture sides, staging spots, the table edge (issue 12).

Scenes are generated (seeded): fixtures and objects moved toward the table's far corners, where the nearest side
of a fixture or the nearest staging point lies beyond the arm; the planner must pick the nearest reachable option
or refuse with a message that says why.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptpnp import panda
from adaptpnp.contracts import ObjectDescription, Pose, SceneDescription
from adaptpnp.geometry import quat_from_yaw
from services.planner.base import PlannerError
from services.planner.offline import reach
from services.planner.offline.footprints import footprint_distance
from services.planner.offline.grounding import (
    FIXTURE_CLEARANCE_M,
    fixture_region,
    place_refusal,
    reason_region,
    toward_target_region,
)
from services.planner.offline.scene_facts import Scene
from services.planner.offline.strategies import STRATEGIES

CARD = (0.15, 0.10, 0.012)
#: A table 1.4 m deep and 1.6 m wide in front of the base: its far corners are 1.5 m away, well beyond reach.
TABLE = (0.0, 1.4, -0.8, 0.8)


def body(name: str, role: str, size, position, yaw_deg: float = 0.0) -> ObjectDescription:  # type: ignore[no-untyped-def]
    return ObjectDescription(
        name=name, role=role, shape="box", size_m=size, position=position, yaw_deg=yaw_deg, upright=True
    )


def scene(
    card_xy: tuple[float, float],
    fixtures: list[ObjectDescription],
    target_xy: tuple[float, float] = (0.45, 0.0),
    table: tuple[float, float, float, float] = TABLE,
    base: tuple[float, float] = (0.0, 0.0),
) -> Scene:
    x0, x1, y0, y1 = table
    d = SceneDescription(
        text=f"A table top at z=0.000 m spans x {x0:.2f} to {x1:.2f} m and y {y0:.2f} to {y1:.2f} m; "
        f"the robot base stands at ({base[0]:.2f}, {base[1]:.2f}). Movable object 'card'.",
        bodies=[
            body("table", "table", (x1 - x0, y1 - y0, 0.05), ((x0 + x1) / 2, (y0 + y1) / 2, -0.025)),
            body("card", "object", CARD, (*card_xy, CARD[2] / 2)),
            *fixtures,
        ],
        table_top_z=0.0,
        table_bounds=table,
        target_object="card",
        target_pose=Pose(position=(*target_xy, CARD[2] / 2), orientation=quat_from_yaw(0.0)),
        gripper_max_aperture_m=0.08,
    )
    return Scene.of(d)


def wall(name: str, xy: tuple[float, float], yaw_deg: float, length: float = 0.30) -> ObjectDescription:
    return body(name, "fixture", (length, 0.03, 0.05), (*xy, 0.025), yaw_deg)


def brute_force_foot(s: Scene, f: ObjectDescription) -> tuple[float, float] | None:
    """The nearest (to the card) anchor 1 cm out of a face toward the card that the reach model admits, by a dense
    scan of the footprint's outline (or None)."""
    x, y, _ = s.obj.position
    yaw = math.radians(f.yaw_deg)
    c, sn = math.cos(yaw), math.sin(yaw)
    hx, hy = f.size_m[0] / 2, f.size_m[1] / 2
    best = None
    for (ax, ay), (bx, by), (nx, ny) in (
        ((hx, -hy), (hx, hy), (1, 0)),
        ((-hx, -hy), (-hx, hy), (-1, 0)),
        ((-hx, hy), (hx, hy), (0, 1)),
        ((-hx, -hy), (hx, -hy), (0, -1)),
    ):
        wnx, wny = c * nx - sn * ny, sn * nx + c * ny
        for t in np.linspace(0.0, 1.0, 401):
            lx, ly = ax + t * (bx - ax), ay + t * (by - ay)
            px, py = f.position[0] + c * lx - sn * ly, f.position[1] + sn * lx + c * ly
            if (x - px) * wnx + (y - py) * wny <= 0:
                continue
            qx, qy = px + FIXTURE_CLEARANCE_M * wnx, py + FIXTURE_CLEARANCE_M * wny
            if reach.within_reach(s.d, qx, qy):
                dist = math.hypot(px - x, py - y)
                if best is None or dist < best[0]:
                    best = (dist, (qx, qy))
    return None if best is None else best[1]


def test_the_reach_model_uses_the_arms_own_constants() -> None:
    assert reach.SHOULDER_REACH_M == panda.MAX_REACH_M
    assert reach.SHOULDER_HEIGHT_M == panda.SHOULDER_HEIGHT_M
    s = scene((0.5, 0.0), [])
    assert reach.max_planar_reach(s.d) == pytest.approx(0.855)
    assert reach.within_reach(s.d, 0.85, 0.0) and not reach.within_reach(s.d, 0.86, 0.0)
    assert not reach.within_reach(s.d, 0.2, 0.0)  # the arm's own base
    assert "beyond the arm's 0.85 m reach" in reach.reach_note(s.d, 1.0, 0.0)


@pytest.mark.parametrize("seed", range(16))
def test_a_fixture_toward_the_far_corners_is_grounded_at_its_nearest_reachable_side(seed: int) -> None:
    """A wall (random heading) 0.75-1.0 m from the base toward a far corner, the card on the far side of it or
    beside it: the anchor is within reach and is the nearest reachable foot (a dense scan agrees), or,
    when no face toward the card is reachable, grounding refuses saying so."""
    rng = np.random.default_rng([seed, 12])
    angle = rng.uniform(-1.0, 1.0)
    r = rng.uniform(0.75, 1.0)
    w = wall("wall", (r * math.cos(angle), r * math.sin(angle)), float(rng.uniform(0.0, 180.0)))
    off = rng.uniform(0.08, 0.2)
    side = rng.uniform(0.0, 2 * math.pi)
    card = (w.position[0] + off * math.cos(side), w.position[1] + off * math.sin(side))
    s = scene(card, [w])
    expected = brute_force_foot(s, w)
    if expected is None:
        with pytest.raises(PlannerError) as err:
            fixture_region(s, w)
        assert "within the arm's reach" in err.value.message and "beyond" in err.value.message
        assert place_refusal(s, "wall") is not None
        return
    region = fixture_region(s, w)
    ax, ay, _ = region.anchor
    assert reach.within_reach(s.d, ax, ay), region.reasoning
    # the same foot: at a corner the anchor goes 1 cm out diagonally, the scan's 1 cm out along a face's normal
    assert math.hypot(ax - expected[0], ay - expected[1]) < 0.015, (region.anchor, expected)


def test_nearest_fixture_passes_over_one_out_of_reach_for_the_next_nearest() -> None:
    far = wall("far_wall", (1.05, 0.30), 90.0)  # 1.1 m from the base: no side reachable
    near = wall("near_wall", (0.62, 0.40), 0.0)
    s = scene((0.92, 0.30), [far, near])
    x, y, _ = s.obj.position
    assert footprint_distance(far, x, y) < footprint_distance(near, x, y)
    region = reason_region(s, "nearest fixture")
    assert "near_wall" in region.text and reach.within_reach(s.d, *region.anchor[:2])
    # the fixture strategies take the reachable one too
    fx = s.tilt_fixture()
    assert fx is not None and fx[0].name == "near_wall"
    plan = STRATEGIES["rotate_then_pick"].build(s)
    assert plan is not None


def test_a_fixture_place_with_nothing_in_reach_is_refused_and_its_strategies_do_not_apply() -> None:
    far = wall("far_wall", (1.25, 0.55), 30.0)
    s = scene((1.15, 0.6), [far])
    for place in ("nearest fixture", "far_wall"):
        why = place_refusal(s, place)
        assert why is not None and "beyond the arm's 0.85 m reach" in why and "far_wall" in why
    assert STRATEGIES["rotate_then_pick"].build(s) is None
    assert s.tilt_fixture() is None and STRATEGIES["fixture_then_grasp"].build(s) is None


@pytest.mark.parametrize("seed", range(8))
def test_toward_target_stays_within_reach_or_is_refused(seed: int) -> None:
    rng = np.random.default_rng([seed, 34])
    a = rng.uniform(-1.0, 1.0)
    card = (1.2 * math.cos(a), 1.2 * math.sin(a) * 0.6)
    target = (float(rng.uniform(0.3, 0.6)), float(rng.uniform(-0.3, 0.3)))
    s = scene(card, [], target_xy=target)
    region = toward_target_region(s)
    assert reach.within_reach(s.d, *region.anchor[:2])
    # with the target far too, no point along the way is reachable: refused, with the distance named
    s = scene(card, [], target_xy=(1.3, -0.7 if card[1] > 0 else 0.7))
    with pytest.raises(PlannerError) as err:
        toward_target_region(s)
    assert "toward its target is within the arm's reach" in err.value.message
    assert STRATEGIES["push_closer_then_pick"].build(s) is None


def test_a_table_whose_edges_are_all_out_of_reach_refuses_the_edge() -> None:
    s = scene((1.9, 0.0), [], target_xy=(1.8, 0.1), table=(1.2, 2.6, -0.8, 0.8))
    why = place_refusal(s, "nearest table edge")
    assert why is not None and "within the arm's 1.00 m reach" in why
    assert STRATEGIES["edge_then_grasp"].build(s) is None
