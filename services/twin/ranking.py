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
    matches; 0 for ``rotate``, whose face changes by design), ``r`` the sampling radius (at least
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
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.plan import PlanStep, Primitive
from adaptpnp.contracts.scene import ObjectSpec, SceneSpec
from adaptpnp.contracts.twin import Candidate, SampleRequest
from adaptpnp.geometry import Quat, box_corners, quat_to_matrix, symmetric_orientation_error
from adaptpnp.sim.render import PANDA_MAX_APERTURE_M
from services.twin.sampler import Outcome, anchor_heading, current_poses, with_heading

#: Weights of the score terms (they sum to 1).
WEIGHTS: dict[str, float] = {"reach": 0.35, "anchor": 0.35, "current": 0.10, "next_skill": 0.20}

PANDA_REACH_MIN_M = 0.25
PANDA_REACH_MAX_M = 0.80
REACH_FALLOFF_M = 0.15
PANDA_SHOULDER_HEIGHT_M = 0.333
APPROACH_CLEARANCE_M = 0.10
APPROACH_REACH_M = 0.80
APPROACH_FALLOFF_M = 0.10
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
    else:
        anchor_q = with_heading(current.orientation, anchor_heading(request, current))
        e = symmetric_orientation_error(pose.orientation, anchor_q, symmetries or obj.symmetries())
    r = max(request.position_radius_m, 0.01)
    y = max(request.yaw_range_rad, math.radians(5.0))
    return math.exp(-0.5 * ((d / r) ** 2 + (e / y) ** 2))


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


def rank(request: SampleRequest, feasible: list[Outcome]) -> list[Ranked]:
    """Feasible outcomes scored and sorted best first (ties: lower sample id first)."""
    assert request.step.object is not None
    obj = request.scene.object(request.step.object)
    current = current_poses(request)[obj.name]
    symmetries = obj.symmetries()
    out = []
    for o in feasible:
        assert o.pose is not None
        terms = score_terms(request, obj, current, o.pose, symmetries)
        score = sum(WEIGHTS[k] * v for k, v in terms.items())
        out.append(Ranked(sample_id=o.sample_id, pose=o.pose, score=score, scores=terms))
    out.sort(key=lambda r: (-r.score, r.sample_id))
    return out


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
    chosen.sort(key=lambda r: (-r.score, r.sample_id))
    return chosen
