"""What every skill shares: its result, the pose errors it is judged by, and checks of the object's state."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.scene import ObjectSpec
from adaptpnp.geometry import box_corners, quat_angle, quat_multiply, quat_to_matrix, wrap_angle
from adaptpnp.sim.world import World


@dataclass
class SkillResult:
    """How a skill ended: success, or a closed-set error code with a message that says what went wrong."""

    success: bool
    code: ErrorCode | None = None
    message: str = ""
    actions: int = 0
    log: list[str] = field(default_factory=list)

    @classmethod
    def ok(cls, message: str, *, actions: int = 0, log: list[str] | None = None) -> SkillResult:
        """A success."""
        return cls(True, None, message, actions, log or [])

    @classmethod
    def fail(cls, code: ErrorCode, message: str, *, actions: int = 0, log: list[str] | None = None) -> SkillResult:
        """A failure with its code."""
        return cls(False, code, message, actions, log or [])


def position_error(pose: Pose, target: Pose, *, planar: bool = False) -> float:
    """Distance between centres, metres (in the xy plane when ``planar``)."""
    d = np.asarray(pose.position, dtype=float) - np.asarray(target.position, dtype=float)
    return float(np.linalg.norm(d[:2] if planar else d))


def orientation_error(spec: ObjectSpec, pose: Pose, target: Pose) -> float:
    """Symmetry-aware geodesic orientation error, radians."""
    return min(quat_angle(quat_multiply(pose.orientation, g), target.orientation) for g in spec.symmetries())


def signed_yaw_error(spec: ObjectSpec, pose: Pose, target: Pose) -> float:
    """Rotation about world z (radians, positive counter-clockwise) that best aligns the object with the target.

    Among the object's symmetric equivalents, the one nearest the target (geodesically) decides the sign,
    so a box 170 degrees off is turned 10 degrees, not 170.
    """
    best, best_angle = math.inf, 0.0
    for g in spec.symmetries():
        q = quat_multiply(pose.orientation, g)
        a = quat_angle(q, target.orientation)
        if a < best - 1e-9:
            best, best_angle = a, world_yaw_between(q, target.orientation)
    return best_angle


def world_yaw_between(q: Sequence[float], target: Sequence[float]) -> float:
    """The turn about world z (radians, counter-clockwise positive) in the rotation taking ``q`` to ``target``: the
    twist of ``target * q^-1`` about z. For two poses resting on the same face it is the whole rotation, whichever
    body axis points up (a heading read off body x means nothing when body x is the one pointing up)."""
    qx, qy, qz, qw = q
    rel = quat_multiply(target, (-qx, -qy, -qz, qw))
    return wrap_angle(2.0 * math.atan2(float(rel[2]), float(rel[3])))


def support_clearance(world: World, points: np.ndarray) -> float:
    """Least height of ``points`` (N x 3, world) above the top of what lies under each: the table, or a fixture
    whose footprint (its axis-aligned extent in x and y) holds the point, the higher where both do. +inf when
    nothing lies under any point; negative when a point is below such a top (inside the fixture, e.g. a finger
    in a 2 cm target pad that the table's height alone would call clear)."""
    pts = np.asarray(points, dtype=float)
    t = world.spec.table
    tops = np.full(len(pts), -np.inf)
    over = (np.abs(pts[:, 0] - t.center[0]) <= t.size[0] / 2) & (np.abs(pts[:, 1] - t.center[1]) <= t.size[1] / 2)
    tops[over] = t.height
    for fixture in world.spec.fixtures:
        c = box_corners(fixture.pose.position, fixture.pose.orientation, fixture.size)
        inside = (
            (pts[:, 0] >= c[:, 0].min())
            & (pts[:, 0] <= c[:, 0].max())
            & (pts[:, 1] >= c[:, 1].min())
            & (pts[:, 1] <= c[:, 1].max())
        )
        tops[inside] = np.maximum(tops[inside], float(c[:, 2].max()))
    has = tops > -np.inf
    if not np.any(has):
        return math.inf
    return float((pts[has, 2] - tops[has]).min())


def finger_under(orn: Sequence[float]) -> bool:
    """Whether a hand at orientation ``orn`` holds with a finger under the object: its closing axis (the hand
    frame's y) more than 30 degrees from horizontal, the object pinched across its thickness off a support."""
    return abs(float(quat_to_matrix(orn)[2, 1])) > 0.5


def lift_direction(orn: Sequence[float]) -> np.ndarray:
    """Unit direction to lift a freshly grasped object off what it rests on: straight up, or for a finger under
    it halfway between straight up and back along the approach, which draws the pinched end away from the edge
    it overhangs as it rises (a card pinched at its raised end on a ramp, lifted straight up, turned in the
    fingers about its low end; lifted along the ramp's normal, the lower finger caught under the ramp's edge)."""
    up = np.array([0.0, 0.0, 1.0])
    if not finger_under(orn):
        return up
    d = up - quat_to_matrix(orn)[:, 2]
    return d / float(np.linalg.norm(d))


def axis_tilt(pose: Pose) -> float:
    """Angle between the body z axis and world z, radians (unfolded: a pose turned over tilts 180 degrees)."""
    return math.acos(float(np.clip(quat_to_matrix(pose.orientation)[2, 2], -1.0, 1.0)))


def lowest_point_z(spec: ObjectSpec, pose: Pose) -> float:
    """World z of the object's lowest point: its box's lowest corner; a mesh's from its contact shape's convex hull
    (the bounding box's corner stands 1.2-3.1 cm under it for the bunny, duck and teddy on their likeliest poses:
    a mesh was set down from that high, and a teddy resting on the table counted as fallen off it)."""
    if spec.mesh is not None:
        from adaptpnp.assets import resting_height

        return float(pose.position[2]) - resting_height(spec.mesh, pose.orientation)
    return float(box_corners(pose.position, pose.orientation, spec.size)[:, 2].min())


def fell_message(world: World, name: str, start: Pose) -> str | None:
    """Why the object counts as fallen (off the table, or tipped over from its start), or None when it has not."""
    pose = world.get_pose(name)
    spec = world.object_spec(name)
    top = world.spec.table.height
    low = lowest_point_z(spec, pose)
    if low < top - 0.02:
        x, y, z = pose.position
        return f"{name!r} fell off the table: it is at ({x:.3f}, {y:.3f}, {z:.3f}), {top - low:.2f} m below the top"
    tipped = up_axis_change(pose, start)
    if tipped > math.radians(25.0):
        return (
            f"{name!r} tipped over while being manipulated (the side facing up turned "
            f"{math.degrees(tipped):.0f} degrees); "
            "push lower or more slowly, or grasp it instead"
        )
    return None


#: An object whose centre is this far beyond the table's edge (and not held) has left the table.
OFF_TABLE_MARGIN_M = 0.02


def objects_off_table(world: World, *, held: str | None = None) -> list[str]:
    """One message per movable object (other than ``held``) that has left the table: below its top or beyond it,
    and not resting on or against a fixture (a card standing in a slot past the table's edge has not fallen).

    Checked after every step for every object, so a side effect (a neighbour shoved off the edge) is reported
    as ``object_fell`` naming the object at once, not found later by a planner still planning for it.
    """
    t = world.spec.table
    fixtures = [f.name for f in world.spec.fixtures]
    out = []
    for name in world.object_names:
        if name == held:
            continue
        pose = world.get_pose(name)
        x, y, z = pose.position
        low = lowest_point_z(world.object_spec(name), pose)
        beyond = max(abs(x - t.center[0]) - t.size[0] / 2, abs(y - t.center[1]) - t.size[1] / 2)
        if low >= t.height - 0.02 and beyond <= OFF_TABLE_MARGIN_M:
            continue
        # below the top or past the edge, but held by a fixture (a card standing in a slot past the edge)
        far_down = low < t.height - t.thickness - 0.05
        if not far_down and any(world.closest_points(name, f, distance=0.002) for f in fixtures):
            continue
        if low < t.height - 0.02:
            out.append(
                f"{name!r} fell off the table: it is at ({x:.3f}, {y:.3f}, {z:.3f}), "
                f"{t.height - low:.2f} m below the top"
            )
        elif beyond > OFF_TABLE_MARGIN_M:
            out.append(
                f"{name!r} left the table: its centre ({x:.3f}, {y:.3f}) is {100 * beyond:.1f} cm beyond the edge"
            )
    return out


def up_axis_change(a: Pose, b: Pose) -> float:
    """Angle (radians) between the body-frame directions that point up in two poses: 0 when resting on the same face."""
    ua, ub = quat_to_matrix(a.orientation)[2], quat_to_matrix(b.orientation)[2]
    return math.acos(float(np.clip(ua @ ub, -1.0, 1.0)))
