"""The moveto sampler: stable placements of the (held) object around the anchor, on any of its resting faces."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from adaptpnp.contracts.scene import ObjectSpec, Shape
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import (
    angle_between,
    heading_of,
    matrix_to_quat,
    quat_from_axis_angle,
    quat_to_matrix,
    up_in_body,
    with_heading,
)
from services.twin.candidates import anchor_heading
from services.twin.scene import current_poses
from services.twin.se2_sampler import generate_se2, placements_on_faces
from services.twin.types import Placement

#: Heading half-range of moveto candidates placed in a given target pose (``anchor_pose``).
TARGET_YAW_RANGE_RAD = math.radians(5.0)
#: An object tilted less than this from its nearest resting face lies on that face (moveto keeps it).
ON_FACE_DEG = 10.0
#: A mesh held off every resting pose is placed on its this many most probable ones.
MESH_RESTS = 2


def resting_orientations(obj: ObjectSpec) -> list[tuple[float, tuple[float, float, float, float]]]:
    """Every orientation in which the object rests on one of its faces, heading 0, with its centre's height
    above the support: a box on each of its six faces; a cylinder on either end or on its side. Sorted by
    that height, lowest (most stable) first. A mesh: its stable resting poses (:func:`adaptpnp.assets.resting_poses`,
    computed with trimesh), most probable first instead."""
    out = []
    if obj.mesh is not None:
        from adaptpnp.assets import resting_poses

        return [(r.height, r.orientation) for r in resting_poses(obj.mesh)]
    if obj.shape is Shape.box:
        for i in range(3):
            for sign in (1.0, -1.0):
                cols = [np.zeros(3) for _ in range(3)]
                cols[i] = np.array([0.0, 0.0, -sign])
                cols[(i + 1) % 3] = np.array([1.0, 0.0, 0.0])
                cols[(i + 2) % 3] = np.cross(cols[i], cols[(i + 1) % 3])
                q = matrix_to_quat(np.column_stack(cols))
                q = with_heading(q, 0.0)
                out.append((obj.size[i] / 2, q))
    else:
        radius, height = obj.size[0] / 2, obj.size[2]
        for q in ((0.0, 0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0), quat_from_axis_angle((1.0, 0.0, 0.0), math.pi / 2)):
            q = tuple(float(c) for c in q)
            out.append((height / 2 if abs(quat_to_matrix(q)[2, 2]) > 0.5 else radius, q))  # type: ignore[arg-type]
    out.sort(key=lambda row: row[0])
    return out  # type: ignore[return-value]


def generate_moveto(request: SampleRequest, sample_ids: Sequence[int]) -> list[Placement]:
    """Stable placements of the (held) object around the anchor.

    With ``anchor_pose`` (a moveto to the task's target pose) the candidates rest in that pose's
    orientation, heading sampled as below about that pose's own heading (:func:`heading_of`, not ``anchor_yaw``),
    so candidate 0 is the anchor pose itself. Else, when the object lies on a face now (tilted less than
    :data:`ON_FACE_DEG` from it), the candidates keep that face (:func:`generate_se2`). Otherwise (a card
    held tilted after a grasp off a wall or a ramp) they rest on its most stable faces (the lowest centre,
    within 1 mm: a card's two broad faces), candidate ``k`` on face ``k mod F``, heading ``anchor_yaw``
    (else the current heading) with the same (x, y, yaw) sampling; candidates ``0..F-1`` stand exactly at
    the anchor. A mesh's faces are its stable resting poses (trimesh): held off all of them, it is placed on its
    :data:`MESH_RESTS` most probable ones.
    """
    assert request.step.object is not None
    obj = request.scene.object(request.step.object)
    current = current_poses(request)[obj.name]
    up_now = up_in_body(current.orientation)
    faces = resting_orientations(obj)
    if request.anchor_pose is not None:
        stable = [tuple(float(c) for c in request.anchor_pose.orientation)]
    elif min(math.degrees(angle_between(up_now, up_in_body(q))) for _, q in faces) <= ON_FACE_DEG:
        return generate_se2(request, sample_ids)
    elif obj.mesh is not None:
        stable = [q for _, q in faces[:MESH_RESTS]]  # its most probable resting poses
    else:
        lowest = faces[0][0]
        stable = [q for h, q in faces if h <= lowest + 0.001]
    yaw0 = anchor_heading(request, current)
    yaw_range = request.yaw_range_rad
    if request.anchor_pose is not None:
        # the target's heading is known: sample close to it, in this sampler's own convention (heading_of; the
        # gateway's anchor_yaw is that heading too, but a caller's may be yaw_of, the x axis's heading, arbitrary
        # when that axis stands near vertical: a bunny on its side was placed 114 degrees from its target)
        yaw0 = heading_of(request.anchor_pose.orientation)
        yaw_range = min(yaw_range, TARGET_YAW_RANGE_RAD)
    return placements_on_faces(request, obj, stable, sample_ids, lambda _face: yaw0, yaw_range)
