"""Ranking of feasible sub-goal candidates (no arm in the twin, so reachability is geometric).

Each candidate gets four terms in [0, 1] (higher is better), reported in ``Candidate.scores``,
and a score that is their weighted sum (:data:`WEIGHTS`):

``reach``
    Whether a Panda at ``spec.robot.base_pose`` can work the object there: the horizontal
    distance from the base within the comfortable band 0.25-0.80 m (falling linearly to 0 over
    15 cm outside it), and a top-down approach point 10 cm above the object's top within 0.80 m
    of the shoulder (0.333 m above the base; falling to 0 at 0.90 m). The term is the smaller of the two.
    Issue 4 replaces this with IK feasibility of the approach.
``anchor``
    Closeness to the anchor point and heading: ``exp(-((d / r)^2 + (e / y)^2) / 2)`` with ``d`` the
    horizontal distance, ``e`` the symmetry-aware orientation error (a box turned 180 degrees
    matches; 0 for ``rotate``, whose face changes by design; the heading error alone when the place
    is a fixture, whose contact decides the tilt), ``r`` the sampling radius (at least
    1 cm) and ``y`` the yaw range (at least 5 degrees).
``current``
    Closeness to the object's current pose (less motion for the skill):
    ``exp(-(d / 0.3 m + e / pi))``.
``next_skill``
    Compatibility with the step after this one (``SampleRequest.next_step``), from a hook per
    next primitive in :data:`NEXT_SKILL_HOOKS`. Now: before a ``grasp`` of the same object, 1 if a
    horizontal extent fits the gripper, else how far the object overhangs the table edge (the
    paper's push-to-edge-then-grasp), full marks at 4 cm. Without a next step, or for other
    primitives, a neutral 1.

``grasp`` (only before a ``grasp`` of the same object, on the few candidates checked)
    The next skill's real check: the grasp planner (:mod:`adaptpnp.grasping`, geometric part: the twin
    holds no arm, so no IK) on the candidate pose, scored by how many collision-free gripper poses it
    finds, up to 30 (:func:`grasp_check`, :func:`check_grasps`). Unchecked candidates count 0. It is not
    weighted into the score: candidates are sorted by ``fixture``, then ``grasp``, then the score.

``fixture`` (only for a step whose ``params["place"]`` names a fixture)
    1 when the settled object touches that fixture (or a fixture joined to it, like a wall's
    chamfer or a slot's floor) tilted more than 10 degrees from its face before the step (it rests
    against the fixture: leaning on a chamfer, up a ramp, dropped into a slot); 0.75 when it
    touches the fixture at table level untilted (a corner against it); 0.5 when it touches the
    fixture untilted but lies up on it (dropped onto a wall's top); 0 otherwise. It is not weighted
    into the score: candidates are sorted by it first, then by ``grasp``, then by score.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.plan import PlanStep, Primitive
from adaptpnp.contracts.scene import ObjectSpec, SceneSpec, Shape
from adaptpnp.contracts.twin import Candidate, SampleRequest
from adaptpnp.geometry import Quat, box_corners, quat_to_matrix, symmetric_orientation_error, wrap_angle
from adaptpnp.grasping import GraspConfig, plan_grasps
from adaptpnp.sim.render import PANDA_MAX_APERTURE_M
from services.twin.fixtures import fixture_group, place_fixture
from services.twin.sampler import Outcome, anchor_heading, current_poses, heading_of, with_heading

#: Weights of the score terms (they sum to 1).
WEIGHTS: dict[str, float] = {"reach": 0.35, "anchor": 0.35, "current": 0.10, "next_skill": 0.20}

PANDA_REACH_MIN_M = 0.25
PANDA_REACH_MAX_M = 0.80
REACH_FALLOFF_M = 0.15
PANDA_SHOULDER_HEIGHT_M = 0.333
APPROACH_CLEARANCE_M = 0.10
APPROACH_REACH_M = 0.80
APPROACH_FALLOFF_M = 0.10
#: The next skill's grasp check: the grasp planner, lighter, stopping at a few collision-free grasps.
TWIN_GRASP_CONFIG = GraspConfig(samples=300, max_pairs=40, approaches=8, enough_free=30)
#: How many of the best candidates get the grasp check before a grasp (the rest keep the estimate).
GRASP_CHECKS = 6
#: Checking stops once this many candidates have full marks (the selector nearly always takes one of the first two).
GRASPS_WANTED = 2
#: Overhang past the table edge that earns full marks before a grasp.
GRASP_OVERHANG_M = 0.04


def _band(value: float, lo: float, hi: float, falloff: float) -> float:
    """1 inside [lo, hi], falling linearly to 0 over ``falloff`` outside it."""
    if value < lo:
        return max(0.0, 1.0 - (lo - value) / falloff)
    if value > hi:
        return max(0.0, 1.0 - (value - hi) / falloff)
    return 1.0


def reach_score(spec: SceneSpec, obj: ObjectSpec, pose: Pose) -> float:
    """Geometric reachability of the object at ``pose`` from the arm base (see the module docstring)."""
    base = np.asarray(spec.robot.base_pose.position, dtype=float)
    pos = np.asarray(pose.position, dtype=float)
    horizontal = float(np.hypot(*(pos[:2] - base[:2])))
    top = float(box_corners(pose.position, pose.orientation, obj.size)[:, 2].max())
    approach = np.array([pos[0], pos[1], top + APPROACH_CLEARANCE_M])
    shoulder = base + np.array([0.0, 0.0, PANDA_SHOULDER_HEIGHT_M])
    r3 = float(np.linalg.norm(approach - shoulder))
    h = _band(horizontal, PANDA_REACH_MIN_M, PANDA_REACH_MAX_M, REACH_FALLOFF_M)
    v = _band(r3, 0.0, APPROACH_REACH_M, APPROACH_FALLOFF_M)
    return min(h, v)


def anchor_score(
    request: SampleRequest, obj: ObjectSpec, current: Pose, pose: Pose, symmetries: Sequence[Quat] | None = None
) -> float:
    """Closeness to the anchor and the anchor heading, symmetry-aware."""
    d = math.hypot(pose.position[0] - request.anchor[0], pose.position[1] - request.anchor[1])
    if request.step.primitive is Primitive.rotate:
        e = 0.0  # the face changes by design; the anchor constrains where it lands
    elif place_fixture(request) is not None:
        e = heading_error(obj, heading_of(pose.orientation), anchor_heading(request, current))  # the fixture tilts it
    else:
        anchor_q = with_heading(current.orientation, anchor_heading(request, current))
        e = symmetric_orientation_error(pose.orientation, anchor_q, symmetries or obj.symmetries())
    r = max(request.position_radius_m, 0.01)
    y = max(request.yaw_range_rad, math.radians(5.0))
    return math.exp(-0.5 * ((d / r) ** 2 + (e / y) ** 2))


def heading_error(obj: ObjectSpec, heading: float, reference: float) -> float:
    """Heading difference (radians), a half turn counting as none for a plain box and any turn for a cylinder."""
    if obj.parts is None and obj.shape is Shape.cylinder:
        return 0.0
    e = abs(wrap_angle(heading - reference))
    return min(e, math.pi - e) if obj.parts is None else e


def current_score(obj: ObjectSpec, current: Pose, pose: Pose, symmetries: Sequence[Quat] | None = None) -> float:
    """Closeness to the current pose (less motion)."""
    d = math.hypot(pose.position[0] - current.position[0], pose.position[1] - current.position[1])
    e = symmetric_orientation_error(pose.orientation, current.orientation, symmetries or obj.symmetries())
    return math.exp(-(d / 0.3 + e / math.pi))


def _grasp_after(spec: SceneSpec, obj: ObjectSpec, pose: Pose, next_step: PlanStep) -> float:
    """Before a grasp: graspable width from above, or overhang past the table edge."""
    if next_step.object not in (None, obj.name):
        return 1.0
    m = quat_to_matrix(pose.orientation)
    for axis in range(3):
        horizontal = abs(m[2, axis]) < 0.3
        if horizontal and obj.size[axis] <= PANDA_MAX_APERTURE_M - 0.005:
            return 1.0
    t = spec.table
    corners = box_corners(pose.position, pose.orientation, obj.size)[:, :2]
    over_x = np.abs(corners[:, 0] - t.center[0]) - t.size[0] / 2
    over_y = np.abs(corners[:, 1] - t.center[1]) - t.size[1] / 2
    overhang = float(max(over_x.max(), over_y.max(), 0.0))
    return min(1.0, overhang / GRASP_OVERHANG_M)


#: The next-skill compatibility hook per next primitive: ``(spec, object, candidate pose, next step) -> [0, 1]``.
NEXT_SKILL_HOOKS: dict[Primitive, Callable[[SceneSpec, ObjectSpec, Pose, PlanStep], float]] = {
    Primitive.grasp: _grasp_after,
}


def next_skill_score(request: SampleRequest, obj: ObjectSpec, pose: Pose) -> float:
    """Compatibility of the candidate with ``request.next_step`` (neutral 1 without a hook)."""
    nxt = request.next_step
    if nxt is None:
        return 1.0
    hook = NEXT_SKILL_HOOKS.get(nxt.primitive)
    return 1.0 if hook is None else float(hook(request.scene, obj, pose, nxt))


@dataclass(frozen=True)
class Ranked:
    """A feasible candidate with its score terms."""

    sample_id: int
    pose: Pose
    score: float
    scores: dict[str, float]

    def to_contract(self, index: int) -> Candidate:
        """The wire form, numbered ``index``."""
        return Candidate(index=index, sample_id=self.sample_id, pose=self.pose, score=self.score, scores=self.scores)


def score_terms(
    request: SampleRequest, obj: ObjectSpec, current: Pose, pose: Pose, symmetries: Sequence[Quat] | None = None
) -> dict[str, float]:
    """The four ranking terms of one candidate."""
    symmetries = symmetries or obj.symmetries()
    return {
        "reach": reach_score(request.scene, obj, pose),
        "anchor": anchor_score(request, obj, current, pose, symmetries),
        "current": current_score(obj, current, pose, symmetries),
        "next_skill": next_skill_score(request, obj, pose),
    }


#: The settled object's lowest point at most this far above the table top counts as at table level.
TABLE_LEVEL_M = 0.005


#: Tilted more than this from its resting face before the step, the object rests *against* the fixture.
FIXTURE_TILT_DEG = 10.0


def fixture_score(spec: SceneSpec, obj: ObjectSpec, current: Pose, outcome: Outcome, group: set[str]) -> float:
    """Rests against the place fixture, tilted by it: 1; touches it at table level but lies as before (a corner
    against it): 0.75; touches it lying as before up on top of it: 0.5; else 0."""
    assert outcome.pose is not None
    if not group.intersection(outcome.contacts):
        return 0.0
    up_before = quat_to_matrix(current.orientation)[2, :]
    up_after = quat_to_matrix(outcome.pose.orientation)[2, :]
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(np.dot(up_before, up_after))))))
    if tilt > FIXTURE_TILT_DEG:
        return 1.0
    lowest = float(box_corners(outcome.pose.position, outcome.pose.orientation, obj.size)[:, 2].min())
    return 0.5 if lowest > spec.table.height + TABLE_LEVEL_M else 0.75


def rank(request: SampleRequest, feasible: list[Outcome]) -> list[Ranked]:
    """Feasible outcomes scored and sorted best first (ties: lower sample id first).

    For a step whose place is a fixture, candidates resting against it come first (the ``fixture`` term).
    """
    assert request.step.object is not None
    obj = request.scene.object(request.step.object)
    current = current_poses(request)[obj.name]
    symmetries = obj.symmetries()
    fixture = place_fixture(request)
    group = fixture_group(request.scene, fixture) if fixture is not None else set()
    out = []
    for o in feasible:
        assert o.pose is not None
        terms = score_terms(request, obj, current, o.pose, symmetries)
        score = sum(WEIGHTS[k] * v for k, v in terms.items())
        if fixture is not None:
            terms["fixture"] = fixture_score(request.scene, obj, current, o, group)
        out.append(Ranked(sample_id=o.sample_id, pose=o.pose, score=score, scores=terms))
    nxt = request.next_step
    if nxt is not None and nxt.primitive is Primitive.grasp and nxt.object in (None, obj.name):
        check_grasps(request, obj, out)
    out.sort(key=order_key)
    return out


def order_key(r: Ranked) -> tuple[float, float, float, int]:
    """Sort key of ranked candidates: the fixture term, then the grasp check (unchecked: 0), then the score."""
    return (-r.scores.get("fixture", 0.0), -r.scores.get("grasp", 0.0), -r.score, r.sample_id)


def check_grasps(request: SampleRequest, obj: ObjectSpec, ranked: list[Ranked]) -> None:
    """Give the most promising candidates before a grasp the ``grasp`` term (:func:`grasp_check`), in place.

    The order of checking: the fixture term, then the score (nearest the current pose first: the least push);
    near-duplicates (1 cm and 5 degrees) are skipped, so the checks step through distinct placements (a card
    a centimetre further up a ramp each time). At most :data:`GRASP_CHECKS` are checked, fewer once
    :data:`GRASPS_WANTED` have full marks; the final order then puts the least push with full marks first
    (pushing further than needed risks sending the card over the ramp's top).
    """

    order = sorted(ranked, key=lambda r: (-r.scores.get("fixture", 0.0), -r.score, r.sample_id))
    symmetries = obj.symmetries()
    checked: list[Ranked] = []
    full = 0
    for r in order:
        if len(checked) >= GRASP_CHECKS or full >= GRASPS_WANTED:
            break
        if any(
            math.dist(r.pose.position, c.pose.position) < 0.01
            and symmetric_orientation_error(r.pose.orientation, c.pose.orientation, symmetries) < math.radians(5.0)
            for c in checked
        ):
            continue
        r.scores["grasp"] = grasp_check(request, obj, r.pose)
        full += r.scores["grasp"] >= 1.0
        checked.append(r)


def grasp_check(request: SampleRequest, obj: ObjectSpec, pose: Pose) -> float:
    """How freely the grasp planner can take the object at ``pose`` (others where they are now): the number of
    collision-free gripper poses it finds, up to ``TWIN_GRASP_CONFIG.enough_free``, as a fraction of that; 0
    when none. Geometric only (no IK: the twin holds no arm). A barely graspable pose (a card whose end just
    clears a ramp's top edge) has a few grasps and ranks below one with room for many: the skill's own grasp
    of it tends to slip."""
    poses = dict(current_poses(request))
    poses[obj.name] = pose
    result = plan_grasps(request.scene, obj.name, poses, config=TWIN_GRASP_CONFIG, seed=request.seed)
    wanted = TWIN_GRASP_CONFIG.enough_free or 1
    return min(1.0, result.counts.get("collision_free", 0) / wanted)


def select_top(request: SampleRequest, ranked: list[Ranked], k: int) -> list[Ranked]:
    """The best ``k``, skipping near-duplicates (closer than a fifth of the sampling radius and yaw range
    to one already chosen) while enough distinct ones remain; best first."""
    assert request.step.object is not None
    obj = request.scene.object(request.step.object)
    sep_m = max(0.002, 0.2 * request.position_radius_m)
    sep_rad = max(math.radians(2.0), 0.2 * request.yaw_range_rad)
    chosen: list[Ranked] = []
    skipped: list[Ranked] = []
    symmetries = obj.symmetries()
    for cand in ranked:
        if len(chosen) >= k:
            break
        duplicate = any(
            math.dist(cand.pose.position, c.pose.position) < sep_m
            and symmetric_orientation_error(cand.pose.orientation, c.pose.orientation, symmetries) < sep_rad
            for c in chosen
        )
        (skipped if duplicate else chosen).append(cand)
    chosen.extend(skipped[: max(0, k - len(chosen))])
    chosen.sort(key=order_key)
    return chosen
