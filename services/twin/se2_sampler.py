"""The SE(2) sampler: (x, y, yaw) around the anchor on a resting face, at the face's height above the table.

A push keeps the object's current face (:func:`generate_se2`); the rotate and moveto samplers put it on other faces
and draw the same way on each (:func:`placements_on_faces`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from adaptpnp.contracts.scene import ObjectSpec
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import with_heading
from services.twin.candidates import anchor_heading, candidate_rng, resting_offset
from services.twin.scene import current_poses
from services.twin.types import Placement


def generate_se2(request: SampleRequest, sample_ids: Sequence[int]) -> list[Placement]:
    """(x, y, yaw) around the anchor on the current resting face, at the current height above the support.

    Position: uniform in the disc of ``position_radius_m`` around the anchor's (x, y). Heading:
    uniform in ``anchor_yaw +- yaw_range_rad``. Candidate 0 is the anchor itself.
    """
    assert request.step.object is not None
    obj = request.scene.object(request.step.object)
    current = current_poses(request)[obj.name]
    yaw0 = anchor_heading(request, current)
    z = request.scene.table.height + resting_offset(obj, current.orientation)
    ax, ay, _ = request.anchor
    radius, yaw_range = request.position_radius_m, request.yaw_range_rad
    out = []
    for k in sample_ids:
        if k == 0:
            x, y, yaw = ax, ay, yaw0
        else:
            u = candidate_rng(request.seed, k).random(3)
            r, theta = radius * math.sqrt(u[0]), 2.0 * math.pi * u[1]
            x, y = ax + r * math.cos(theta), ay + r * math.sin(theta)
            yaw = yaw0 + yaw_range * (2.0 * u[2] - 1.0)
        out.append(Placement(int(k), (float(x), float(y), float(z)), with_heading(current.orientation, yaw)))
    return out


def placements_on_faces(
    request: SampleRequest,
    obj: ObjectSpec,
    faces: Sequence[Sequence[float]],
    sample_ids: Sequence[int],
    heading: Callable[[Sequence[float]], float],
    yaw_range: float,
) -> list[Placement]:
    """Candidate ``k`` rests on face ``k mod F`` (an orientation) on the table around the anchor.

    Candidates ``0..F-1`` stand exactly at the anchor with heading ``heading(face)``; later ones are drawn
    uniformly in the disc of ``position_radius_m`` and ``heading(face) +- yaw_range``, like push candidates.
    """
    ax, ay, _ = request.anchor
    radius = request.position_radius_m
    out = []
    for k in sample_ids:
        face = faces[k % len(faces)]
        yaw0 = heading(face)
        if k < len(faces):
            x, y, yaw = ax, ay, yaw0
        else:
            u = candidate_rng(request.seed, k).random(3)
            r, theta = radius * math.sqrt(u[0]), 2.0 * math.pi * u[1]
            x, y = ax + r * math.cos(theta), ay + r * math.sin(theta)
            yaw = yaw0 + yaw_range * (2.0 * u[2] - 1.0)
        q = with_heading(face, yaw)
        z = request.scene.table.height + resting_offset(obj, q)
        out.append(Placement(int(k), (float(x), float(y), float(z)), q))
    return out
