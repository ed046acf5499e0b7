"""The rotate sampler: the object tipped 90 degrees about a support edge onto each neighbouring face, then (x, y,
yaw) around the anchor on that face; a face that stands the object up over an adjacent low fixed stop lands where
the pivot over that stop puts it."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.scene import ObjectSpec, SceneSpec, Shape
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import (
    box_corners,
    heading_of,
    quat_from_axis_angle,
    quat_multiply,
    quat_to_matrix,
    up_in_body,
    with_heading,
)
from adaptpnp.pivot import find_stop, stood_up_center, tips_without_stop, top_at
from services.twin.candidates import candidate_rng, resting_offset
from services.twin.scene import current_poses
from services.twin.se2_sampler import placements_on_faces
from services.twin.types import Placement, TwinError


def edge_rotations(q: Sequence[float]) -> list[tuple[float, float, float, float]]:
    """Orientations after tipping 90 degrees about a support edge: onto each face adjacent to the one down now.

    The edges are those parallel to the body axes that lie (nearly) horizontal: turning +-90 degrees
    about each such axis's world direction puts a neighbouring face down (four for a box lying on a face).
    """
    m = quat_to_matrix(q)
    out = []
    for axis in range(3):
        if abs(m[2, axis]) < 0.5:
            direction = m[:, axis]
            for angle in (math.pi / 2, -math.pi / 2):
                turned = quat_multiply(quat_from_axis_angle(direction, angle), q)
                out.append((float(turned[0]), float(turned[1]), float(turned[2]), float(turned[3])))
    return out


#: A mesh's resting pose whose down side is within this of the current one's is the one it rests on now.
SAME_REST_DEG = 10.0


def mesh_rotations(obj: ObjectSpec, q: Sequence[float]) -> list[tuple[float, float, float, float]]:
    """A mesh's other stable resting poses (trimesh's, :func:`adaptpnp.assets.resting_poses`), most probable first,
    each at the current heading: a mesh has no faces to tip over an edge onto, but it has these."""
    from adaptpnp.assets import resting_poses

    assert obj.mesh is not None
    up = quat_to_matrix(q)[2, :]
    yaw = heading_of(q)
    return [
        with_heading(r.orientation, yaw)
        for r in resting_poses(obj.mesh)
        if float(np.dot(r.up(), up)) < math.cos(math.radians(SAME_REST_DEG))
    ]


def generate_rotate(request: SampleRequest, sample_ids: Sequence[int]) -> list[Placement]:
    """Tipped onto a neighbouring face about a support edge, then (x, y, yaw) around the anchor on that face.

    Candidate ``k`` uses face ``k mod F`` of the ``F`` neighbouring faces (:func:`edge_rotations`);
    candidates ``0..F-1`` stand exactly at the anchor, the heading kept (or ``anchor_yaw``); later ones
    are drawn like push candidates. A face that stands the object up (its centre rises) over a low fixed
    stop at its leading bottom edge (:func:`adaptpnp.pivot.find_stop`, the support the rotate skill
    pivots against) lands where that pivot puts it instead (:func:`stand_up_landings`). The faces are ordered
    by :func:`order_faces` (candidate 0 on the first). A mesh's faces are its other stable resting poses
    (:func:`mesh_rotations`).
    """
    assert request.step.object is not None
    obj = request.scene.object(request.step.object)
    current = current_poses(request)[obj.name]
    if obj.mesh is not None:
        faces = mesh_rotations(obj, current.orientation)
    else:
        faces = order_faces(request.scene, obj, current, edge_rotations(current.orientation))
    if not faces:
        raise TwinError(
            ErrorCode.invalid_request, f"{obj.name!r} rests on no face with a horizontal edge; it cannot be rotated"
        )
    placed = placements_on_faces(
        request,
        obj,
        faces,
        sample_ids,
        lambda face: float(request.anchor_yaw) if request.anchor_yaw is not None else heading_of(face),
        request.yaw_range_rad,
    )
    landings = stand_up_landings(request.scene, obj, current, faces)
    if not landings:
        return placed
    out = []
    for pl in placed:
        i = pl.sample_id % len(faces)
        if i not in landings:
            out.append(pl)
            continue
        x, y, base = landings[i]
        q = tuple(float(c) for c in faces[i])
        if pl.sample_id >= len(faces):  # a little scatter about the landing: 1 cm, 3 degrees
            u = candidate_rng(request.seed, pl.sample_id).random(3)
            r, theta = STAND_UP_SCATTER_M * math.sqrt(u[0]), 2.0 * math.pi * u[1]
            x, y = x + r * math.cos(theta), y + r * math.sin(theta)
            q = with_heading(q, heading_of(q) + STAND_UP_SCATTER_RAD * (2.0 * u[2] - 1.0))
        out.append(Placement(pl.sample_id, (x, y, base + resting_offset(obj, q)), q))  # type: ignore[arg-type]
    return out


def order_faces(
    scene: SceneSpec, obj: ObjectSpec, current: Pose, faces: Sequence[tuple[float, float, float, float]]
) -> list[tuple[float, float, float, float]]:
    """The faces of ``faces`` the rotate skill can reach (tipping down, or standing up over a stop,
    :func:`adaptpnp.pivot.find_stop`, or where friction holds the pivot, :func:`adaptpnp.pivot.tips_without_stop`),
    the one the scene's target rests the object on first; all of them, those first, when it reaches none. The
    twin's best-ranked rotate toward a target on a pad stood a box on its 14-17 cm end (the most grasps after it),
    which the skill refuses with no stop there, when its long side on the pad was the target's face (tip-pad
    scenes seeds 5, 7, 8)."""
    m = quat_to_matrix(current.orientation)
    up_axis = int(np.argmax(np.abs(m[2, :])))
    up_sign = float(np.sign(m[2, up_axis]))
    height_now = resting_offset(obj, current.orientation)
    corners = box_corners(current.position, current.orientation, obj.size)
    target = scene.target.pose if scene.target is not None and scene.target.object == obj.name else None
    mu = obj.friction * scene.table.friction

    def key(face: tuple[float, float, float, float]) -> tuple[bool, bool]:
        reachable = True
        if resting_offset(obj, face) > height_now + 1e-3:  # standing up: a stop, or friction, must hold the pivot
            u = quat_to_matrix(face)[:2, up_axis] * up_sign
            if np.linalg.norm(u) >= 0.5:
                u = u / np.linalg.norm(u)
                width = float(np.ptp(corners[:, :2] @ u))
                reachable = find_stop(scene, obj, current, u, max_height=2 * height_now / 3) is not None or (
                    tips_without_stop(mu, 2 * height_now, width)
                )
        on_target = target is not None and _same_face(obj, face, target.orientation)
        return (not reachable, not on_target)

    keys = [key(f) for f in faces]
    ordered = [f for _, f in sorted(zip(keys, faces, strict=True), key=lambda kf: kf[0])]
    reachable = [f for f, k in zip(faces, keys, strict=True) if not k[0]]
    return ordered[: len(reachable)] if reachable else ordered


def _same_face(obj: ObjectSpec, q: Sequence[float], goal: Sequence[float]) -> bool:
    """Whether two orientations rest the object on the same face (or a symmetric equivalent), within 15 degrees."""
    goal_up, within = up_in_body(goal), math.cos(math.radians(15.0))
    return any(float(up_in_body(quat_multiply(q, g)) @ goal_up) > within for g in obj.symmetries())


#: Scatter of stand-up candidates about the pivot's landing place.
STAND_UP_SCATTER_M = 0.01
STAND_UP_SCATTER_RAD = math.radians(3.0)


def stand_up_landings(
    scene: SceneSpec, obj: ObjectSpec, current: Pose, faces: Sequence[Sequence[float]]
) -> dict[int, tuple[float, float, float]]:
    """For each face of ``faces`` that stands the object up over a stop: ``(x, y, support z)`` where it lands.

    The tipping direction of a face is where its rotation moves the top; the stop is looked for as the rotate
    skill does (a fixture at most a third of the object's current height, meeting its leading bottom edge
    within a few centimetres); the landing centre is half the current height beyond the stop's near face
    (:func:`adaptpnp.pivot.stood_up_center`), on the stop's top when the stop reaches under it.
    """
    if obj.shape is not Shape.box or not scene.fixtures:
        return {}
    m = quat_to_matrix(current.orientation)
    up_axis = int(np.argmax(np.abs(m[2, :])))  # the body axis that points (most nearly) up now
    up_sign = float(np.sign(m[2, up_axis]))
    height_now = resting_offset(obj, current.orientation)
    out = {}
    for i, face in enumerate(faces):
        if resting_offset(obj, face) <= height_now + 1e-3:
            continue  # tipping down: no support needed
        u = quat_to_matrix(face)[:2, up_axis] * up_sign  # where the tip moves the top: the tipping direction
        if np.linalg.norm(u) < 0.5:
            continue
        stop = find_stop(scene, obj, current, u, max_height=2 * height_now / 3)
        if stop is None:
            continue
        x, y = stood_up_center(obj, current, u, stop)
        fixture = next(f for f in scene.fixtures if f.name == stop.fixture)
        top = top_at(fixture, x, y, below=scene.table.height + 2 * height_now)
        out[i] = (x, y, max(scene.table.height, top if top is not None else scene.table.height))
    return out
