"""Ranking of feasible sub-goal candidates: cheap geometric scores for all, IK reachability for the best few.

Each candidate gets four terms in [0, 1] (higher is better), reported in ``Candidate.scores``,
and a score that is their weighted sum (:data:`WEIGHTS`):

``reach``
    A cheap geometric estimate of whether a Panda at ``spec.robot.base_pose`` can work the object there:
    the horizontal distance from the base within the comfortable band 0.25-0.80 m (falling linearly to 0
    over 15 cm outside it), and a top-down approach point 10 cm above the object's top within 0.80 m
    of the shoulder (0.333 m above the base; falling to 0 at 0.90 m). The term is the smaller of the two.
    The ``ik`` term below is the real check, on the best few.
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
    next primitive in :data:`NEXT_SKILL_HOOKS`. The one hook: before a ``grasp`` of the same object, 1 if a
    horizontal extent fits the gripper, else how far the object overhangs the table edge (the
    paper's push-to-edge-then-grasp), full marks at 4 cm. Without a next step, or for other
    primitives, a neutral 1.

``grasp`` (only before a ``grasp`` of the same object, on the few candidates checked)
    The next skill's real check: the grasp planner (:mod:`adaptpnp.grasping`, with the twin's kinematics for
    its IK filter: ``ik_grasp`` below) on the candidate pose, scored by how many collision-free gripper poses it
    finds, up to 30 (:func:`grasp_check`, :func:`check_grasps`). Unchecked candidates count 0. It is not
    weighted into the score: candidates are sorted by ``fixture``, then ``grasp``, then the score.

``fixture`` (only for a step whose ``params["place"]`` names a fixture)
    1 when the settled object touches that fixture (or a fixture joined to it, like a wall's
    chamfer or a slot's floor) tilted more than 10 degrees from its face before the step (it rests
    against the fixture: leaning on a chamfer, up a ramp, dropped into a slot); 0.75 when it
    touches the fixture at table level untilted (a corner against it); 0.5 when it touches the
    fixture untilted but lies up on it (dropped onto a wall's top); 0 otherwise. It is not weighted
    into the score: candidates are sorted by it (after reachability), then by ``grasp``, then by score.

``ik`` (on the best :data:`IK_CHECKS` candidates at most, in the order below)
    Reachability for the arm's kinematics (:mod:`services.twin.reach`: the executor's IK on a kinematics-only
    Panda in its own pybullet client): 1 when every hand pose the step's skill needs for the candidate has a
    joint solution within the limits (push: the pre-contact and the contact pose; rotate: the pusher contact;
    moveto: the place and pre-place hold; a tool push: the hand on the tool's handle at the candidate's tool
    pose), else 0. ``ik_grasp`` (before a grasp, on the grasp-checked candidates): 1 when one of the
    collision-free grasps the check found has a joint solution, else 0 (absent when it found none).
    ``tool`` (a tool step, on the checked candidates): 1 when the tool's pose at the sub-goal was placed and
    settled (:mod:`services.twin.tools`, ``Candidate.tool_pose``), else 0 (and ``ik`` 0).

Order (:func:`order_key`): reachable candidates (``ik`` 1, no ``ik_grasp`` 0) first, then the unchecked, then
the unreachable (``ik`` or ``ik_grasp`` 0), each group by ``fixture``, ``grasp``, score. Unreachable candidates
are ranked last rather than rejected: when nothing is reachable (an object beyond the arm's reach, before the
planner turns to a tool) the step still gets its sub-goals, and the executor's ``out_of_reach`` is what the
reflection hears. The checks stop once :attr:`SampleRequest.top_k` distinct reachable candidates are found.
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
from adaptpnp.geometry import (
    Quat,
    angle_between,
    box_corners,
    heading_of,
    quat_to_matrix,
    symmetric_orientation_error,
    up_in_body,
    with_heading,
    wrap_angle,
)
from adaptpnp.grasping import GraspConfig, SceneCollider, plan_grasps
from adaptpnp.sim.render import PANDA_MAX_APERTURE_M
from services.twin.candidates import anchor_heading
from services.twin.fixtures import fixture_group, place_fixture
from services.twin.reach import grasp_ik, hand_poses, kinematics, reach_rng, reachable
from services.twin.scene import current_poses
from services.twin.tools import place_tool, tool_hand_poses, tool_of
from services.twin.types import SettleOutcome
from services.twin.world_cache import WorldCache

#: Weights of the score terms (they sum to 1).
WEIGHTS: dict[str, float] = {"reach": 0.35, "anchor": 0.35, "current": 0.10, "next_skill": 0.20}

PANDA_REACH_MIN_M = 0.25
PANDA_REACH_MAX_M = 0.80
REACH_FALLOFF_M = 0.15
PANDA_SHOULDER_HEIGHT_M = 0.333
APPROACH_CLEARANCE_M = 0.10
APPROACH_REACH_M = 0.80
APPROACH_FALLOFF_M = 0.10
#: The next skill's grasp check: the grasp planner, lighter, stopping at a few collision-free grasps, of which the
#: best :attr:`GraspConfig.ik_checks` are IK-checked until one has a joint solution.
TWIN_GRASP_CONFIG = GraspConfig(
    samples=300, max_pairs=40, approaches=8, enough_free=30, ik_checks=4, wanted=1, first_hit=True
)
#: At most this many candidates get the IK check (the rest keep the geometric estimate).
IK_CHECKS = 8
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


@dataclass
class Ranked:
    """A feasible candidate with its score terms (and, at a tool step, the tool's pose once it is placed)."""

    sample_id: int
    pose: Pose
    score: float
    scores: dict[str, float]
    tool_pose: Pose | None = None

    def to_contract(self, index: int) -> Candidate:
        """The wire form, numbered ``index``."""
        return Candidate(
            index=index,
            sample_id=self.sample_id,
            pose=self.pose,
            score=self.score,
            scores=self.scores,
            tool_pose=self.tool_pose,
        )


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


def fixture_score(spec: SceneSpec, obj: ObjectSpec, current: Pose, outcome: SettleOutcome, group: set[str]) -> float:
    """Rests against the place fixture, tilted by it: 1; touches it at table level but lies as before (a corner
    against it): 0.75; touches it lying as before up on top of it: 0.5; else 0."""
    assert outcome.pose is not None
    if not group.intersection(outcome.contacts):
        return 0.0
    tilt = math.degrees(angle_between(up_in_body(current.orientation), up_in_body(outcome.pose.orientation)))
    if tilt > FIXTURE_TILT_DEG:
        return 1.0
    lowest = float(box_corners(outcome.pose.position, outcome.pose.orientation, obj.size)[:, 2].min())
    return 0.5 if lowest > spec.table.height + TABLE_LEVEL_M else 0.75


def rank(request: SampleRequest, feasible: list[SettleOutcome], *, cache: WorldCache | None = None) -> list[Ranked]:
    """Feasible outcomes scored and sorted best first (ties: lower sample id first), see the module docstring.

    ``cache`` holds the twin world a tool step's tool poses are settled in (default: the process's).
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
    check_reach(request, obj, current, out, cache=cache)
    out.sort(key=order_key)
    return out


def reach_group(r: Ranked) -> int:
    """0: checked reachable; 1: not checked; 2: unreachable (``ik`` or ``ik_grasp`` 0)."""
    if r.scores.get("ik") == 0.0 or r.scores.get("ik_grasp") == 0.0:
        return 2
    return 0 if r.scores.get("ik") == 1.0 else 1


def order_key(r: Ranked) -> tuple[float, float, float, float, int]:
    """Sort key of ranked candidates: reachability (:func:`reach_group`), the fixture term, the grasp check
    (unchecked: 0), the score."""
    return (reach_group(r), -r.scores.get("fixture", 0.0), -r.scores.get("grasp", 0.0), -r.score, r.sample_id)


def check_reach(
    request: SampleRequest, obj: ObjectSpec, current: Pose, ranked: list[Ranked], *, cache: WorldCache | None = None
) -> None:
    """Give the best candidates (by :func:`order_key` so far) the ``ik`` term, in place: at most :data:`IK_CHECKS`,
    fewer once ``request.top_k`` reachable candidates distinct by :func:`select_top`'s separation are found.

    At a tool step each checked candidate first gets its tool pose (:func:`services.twin.tools.place_tool`) and
    the ``tool`` term: 1 placed, 0 no feasible tool pose (then ``ik`` is 0 too: nothing to reach)."""
    tool = tool_of(request)
    kin = kinematics(request.scene)
    sep_m, sep_rad = _separation(request)
    symmetries = obj.symmetries()
    found: list[Ranked] = []
    for n, r in enumerate(sorted(ranked, key=order_key)):
        if n >= IK_CHECKS or len(found) >= request.top_k:
            break
        if tool:
            r.tool_pose, _why = place_tool(request, r.sample_id, r.pose, cache=cache)
            r.scores["tool"] = 0.0 if r.tool_pose is None else 1.0
            if r.tool_pose is None:
                r.scores["ik"] = 0.0
                continue
            poses = tool_hand_poses(request, r.tool_pose, r.pose)
        else:
            poses = hand_poses(request, obj, current, r.pose)
        if not poses:
            return
        r.scores["ik"] = 1.0 if reachable(kin, poses, reach_rng(request.seed, r.sample_id)) is None else 0.0
        if reach_group(r) == 0 and not any(_near(r, c, sep_m, sep_rad, symmetries) for c in found):
            found.append(r)


def _separation(request: SampleRequest) -> tuple[float, float]:
    """Candidates closer than this (metres and radians) count as near-duplicates in :func:`select_top`."""
    return max(0.002, 0.2 * request.position_radius_m), max(math.radians(2.0), 0.2 * request.yaw_range_rad)


def _near(a: Ranked, b: Ranked, sep_m: float, sep_rad: float, symmetries: Sequence[Quat]) -> bool:
    return (
        math.dist(a.pose.position, b.pose.position) < sep_m
        and symmetric_orientation_error(a.pose.orientation, b.pose.orientation, symmetries) < sep_rad
    )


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
    collider = SceneCollider(request.scene, current_poses(request))  # one for every check: only the object moves
    try:
        for r in order:
            if len(checked) >= GRASP_CHECKS or full >= GRASPS_WANTED:
                break
            if any(
                math.dist(r.pose.position, c.pose.position) < 0.01
                and symmetric_orientation_error(r.pose.orientation, c.pose.orientation, symmetries) < math.radians(5.0)
                for c in checked
            ):
                continue
            r.scores["grasp"], ik_grasp = grasp_check(request, obj, r.pose, r.sample_id, collider=collider)
            if ik_grasp is not None:
                r.scores["ik_grasp"] = ik_grasp
            full += r.scores["grasp"] >= 1.0 and ik_grasp == 1.0
            checked.append(r)
    finally:
        collider.close()


def grasp_check(
    request: SampleRequest, obj: ObjectSpec, pose: Pose, sample_id: int = 0, *, collider: SceneCollider | None = None
) -> tuple[float, float | None]:
    """How freely the grasp planner can take the object at ``pose`` (others where they are now), and whether the
    arm reaches one of those grasps: the number of collision-free gripper poses it finds, up to
    ``TWIN_GRASP_CONFIG.enough_free``, as a fraction of that (0 when none); and 1 when one of the best
    ``TWIN_GRASP_CONFIG.ik_checks`` of them has a joint solution on the twin's kinematics
    (:func:`services.twin.reach.grasp_ik`), else 0. A barely graspable pose (a card whose end just clears a
    ramp's top edge) has a few grasps and ranks below one with room for many: the skill's own grasp of it tends
    to slip. With no collision-free grasp the second is None (nothing to reach: the ``grasp`` term says it).

    ``collider``: a :class:`~adaptpnp.grasping.SceneCollider` of the scene at the current poses to reuse (the object
    is moved to ``pose`` in it)."""
    poses = dict(current_poses(request))
    poses[obj.name] = pose
    if collider is not None:
        collider.set_pose(obj.name, pose)
    ik = grasp_ik(kinematics(request.scene), reach_rng(request.seed, sample_id, salt=1))
    result = plan_grasps(
        request.scene, obj.name, poses, ik=ik, config=TWIN_GRASP_CONFIG, seed=request.seed, collider=collider
    )
    wanted = TWIN_GRASP_CONFIG.enough_free or 1
    free = result.counts.get("collision_free", 0)
    if not free:
        return 0.0, None
    return min(1.0, free / wanted), 1.0 if result.counts.get("ik_feasible", 0) > 0 else 0.0


def select_top(request: SampleRequest, ranked: list[Ranked], k: int) -> list[Ranked]:
    """The best ``k``, skipping near-duplicates (closer than a fifth of the sampling radius and yaw range
    to one already chosen) while enough distinct ones remain; best first."""
    assert request.step.object is not None
    obj = request.scene.object(request.step.object)
    sep_m, sep_rad = _separation(request)
    chosen: list[Ranked] = []
    skipped: list[Ranked] = []
    symmetries = obj.symmetries()
    for cand in ranked:
        if len(chosen) >= k:
            break
        duplicate = any(_near(cand, c, sep_m, sep_rad, symmetries) for c in chosen)
        (skipped if duplicate else chosen).append(cand)
    chosen.extend(skipped[: max(0, k - len(chosen))])
    chosen.sort(key=order_key)
    return chosen
