"""The offline selector: which of the twin's rendered sub-goal candidates a step executes.

For a step that brings the object to its target (``place="target"``): a ``rotate`` step takes the candidate
on the target's face (which face ends down is what a tip decides), any other step the candidate nearest the
target pose in position and heading (:data:`YAW_WEIGHT_M_PER_RAD`), or nearest a target region's centre.
Any other step takes the twin's best-ranked candidate (the lowest number). The answer is always one of the
request's candidate numbers.
"""

from __future__ import annotations

import math

import numpy as np

from adaptpnp.contracts import CandidateView, ObjectDescription, Primitive, SelectRequest, SelectResponse
from adaptpnp.geometry import (
    box_symmetries,
    cylinder_symmetries,
    heading_of,
    quat_multiply,
    quat_to_matrix,
    symmetric_orientation_error,
    wrap_angle,
)
from services.planner.base import check_candidates

#: Selection score: position error (m) + YAW_WEIGHT_M_PER_RAD * symmetry-blind yaw error (rad).
#: One success tolerance of each counts the same: 3 cm of position error weighs as much as 10 degrees of yaw.
YAW_WEIGHT_M_PER_RAD = 0.03 / math.radians(10.0)


def _yaw_sym_deg(obj: ObjectDescription, up: int = 2) -> float:
    """Yaw period of the object's footprint resting with body axis ``up`` up: 360 / (its rotational symmetry order
    about world z), degrees."""
    if obj.shape == "cylinder":
        return 0.0 if up == 2 else 180.0
    if obj.shape == "mesh":
        return 360.0  # a mesh is taken as asymmetric (as its spec's symmetries say)
    sx, sy = (v for i, v in enumerate(obj.size_m) if i != up)
    return 90.0 if abs(sx - sy) < 1e-4 else 180.0


def _yaw_error(yaw: float, target: float, period_deg: float) -> float:
    """Symmetry-blind heading error (radians): headings a multiple of ``period_deg`` apart count as equal."""
    if period_deg <= 0.0:
        return 0.0
    order = 360.0 / period_deg
    return abs(wrap_angle((yaw - target) * order)) / order


def _symmetries(obj: ObjectDescription | None) -> list[tuple[float, float, float, float]]:
    """Body-frame rotations that leave the described shape unchanged (a box's half turns, a cylinder's spin)."""
    if obj is None:
        return [(0.0, 0.0, 0.0, 1.0)]
    if obj.shape == "cylinder":
        return cylinder_symmetries()
    return box_symmetries(obj.size_m)


def face_error(obj: ObjectDescription | None, q: tuple[float, ...], q_goal: tuple[float, ...]) -> float:
    """Angle (radians) between the body-frame up directions of two orientations, minimised over the symmetries.

    0 when both rest on the same face (or a symmetric one), whatever their headings: which face ends down is
    what a rotation about a support edge decides.
    """
    goal_up = quat_to_matrix(q_goal)[2, :]
    best = math.pi
    for g in _symmetries(obj):
        up = quat_to_matrix(quat_multiply(q, g))[2, :]
        best = min(best, math.acos(float(np.clip(up @ goal_up, -1.0, 1.0))))
    return best


#: A rotate candidate whose up face is within this angle of the target's rests on the target's face.
SAME_FACE_RAD = math.radians(10.0)


def select(request: SelectRequest, *, backend: str = "offline") -> SelectResponse:
    """The candidate the step should execute (see the module docstring), with the reason in words."""
    check_candidates(request.candidates)
    d = request.description
    step = request.step
    about_target = step.params.get("place") == "target" and step.object in (None, d.target_object)
    best_ranked = min(request.candidates, key=lambda c: c.index)
    if about_target and d.target_pose is not None and step.primitive is Primitive.rotate:
        return _select_face(request, backend=backend)
    if about_target and d.target_pose is not None:
        obj = next((b for b in d.bodies if b.name == d.target_object), None)
        up = int(np.argmax(np.abs(quat_to_matrix(d.target_pose.orientation)[2, :])))  # the target's up axis
        period = _yaw_sym_deg(obj, up) if obj is not None else 180.0
        target_yaw = heading_of(d.target_pose.orientation)

        def score(c):  # type: ignore[no-untyped-def]
            pos = math.dist(c.pose.position, d.target_pose.position)  # type: ignore[union-attr]
            yaw = _yaw_error(heading_of(c.pose.orientation), target_yaw, period)
            return pos + YAW_WEIGHT_M_PER_RAD * yaw, pos, yaw

        scored = sorted(((score(c), c.index, c) for c in request.candidates), key=lambda t: (t[0][0], t[1]))
        (total, pos, yaw), _, best = scored[0]
        reasoning = (
            f"Step {step.label()} should bring '{d.target_object}' to its target pose; candidate {best.index} is "
            f"nearest it: {pos * 100:.1f} cm and {math.degrees(yaw):.1f} deg away (score {total:.4f} = position "
            f"error + {YAW_WEIGHT_M_PER_RAD:.3f} m/rad x yaw error, yaw modulo {period:.0f} deg)."
        )
        return SelectResponse(index=best.index, reasoning=reasoning, backend=backend)
    if about_target and d.target_region_center is not None:
        c0 = d.target_region_center
        best = min(request.candidates, key=lambda c: (math.dist(c.pose.position, c0), c.index))
        dist = math.dist(best.pose.position, c0)
        reasoning = (
            f"Step {step.label()} should bring '{d.target_object}' into its target region; candidate {best.index} "
            f"is nearest the region centre ({dist * 100:.1f} cm)."
        )
        return SelectResponse(index=best.index, reasoning=reasoning, backend=backend)
    return SelectResponse(
        index=best_ranked.index,
        reasoning=f"Step {step.label()} has no target to compare against; I take the twin's best-ranked candidate "
        f"{best_ranked.index}.",
        backend=backend,
    )


def _select_face(request: SelectRequest, *, backend: str) -> SelectResponse:
    """A rotate step toward the target: the candidate on the target's face first, then the nearest in pose.

    A rotation about a support edge decides which face ends down; where it lands is for the next step. So
    candidates on the target's resting face (:func:`face_error` under :data:`SAME_FACE_RAD`) come first, and
    among them the nearest by position error + :data:`YAW_WEIGHT_M_PER_RAD` x symmetry-aware geodesic error.
    """
    d = request.description
    step = request.step
    target = d.target_pose
    assert target is not None
    obj = next((b for b in d.bodies if b.name == d.target_object), None)
    syms = _symmetries(obj)

    def key(c: CandidateView) -> tuple[bool, float, int]:
        face = face_error(obj, c.pose.orientation, target.orientation)
        pos = math.dist(c.pose.position, target.position)
        rot = symmetric_orientation_error(c.pose.orientation, target.orientation, syms)
        return face > SAME_FACE_RAD, pos + YAW_WEIGHT_M_PER_RAD * rot, c.index

    best = min(request.candidates, key=key)
    wrong_face, total, _ = key(best)
    n_same = sum(1 for c in request.candidates if not key(c)[0])
    face_deg = math.degrees(face_error(obj, best.pose.orientation, target.orientation))
    reasoning = (
        f"Step {step.label()} tips '{d.target_object}' onto another face: what matters is which face ends down. "
        f"{n_same} of {len(request.candidates)} candidates rest on the target pose's face"
        + (
            f"; of those, candidate {best.index} is nearest the target pose (score {total:.4f} = position error + "
            f"{YAW_WEIGHT_M_PER_RAD:.3f} m/rad x orientation error)."
            if not wrong_face
            else f"; none does, so I take candidate {best.index}, whose up face is nearest the target's "
            f"({face_deg:.0f} deg off)."
        )
    )
    return SelectResponse(index=best.index, reasoning=reasoning, backend=backend)
