"""The tipping geometry of the rotate skill: which support edge to tip about, toward which face.

Tipping 90 degrees toward a horizontal direction ``u`` puts the face that now looks along ``u`` down, so
each resting face adjacent to the current one has one (or, for a symmetric box, two opposite) tipping
directions; :func:`tip_plans` lists those that land on the sub-goal's face (symmetry-aware), the support
edge closest to the sub-goal first.

A mesh has no box faces: :func:`mesh_tip_plans` takes its real geometry, the convex hull of its contact shape
(:func:`adaptpnp.assets.contact_vertices`). The sub-goal (one of its resting poses) names the body direction
that must end pointing down; it points down and sideways now, toward ``u``: tipping toward ``u`` by the angle
between it and straight down puts it down. The pivot is the hull's support on the table farthest along ``u``
(an edge or a point of its support polygon), the push point the hull's back along ``-u``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import ObjectSpec
from adaptpnp.geometry import quat_from_axis_angle, quat_multiply, quat_to_matrix, up_in_body
from adaptpnp.pivot import Stop


@dataclass(frozen=True)
class TipPlan:
    """One tipping move: toward ``direction`` about the support edge at ``edge_point``."""

    direction: np.ndarray  # unit xy direction the object tips toward
    axis: int  # body axis that ends pointing down (either sign, for symmetric boxes)
    edge_point: np.ndarray  # middle of the support edge, xy
    push_point: np.ndarray  # middle of the opposite face, xy
    face_width: float  # extent of the pushed face along the edge, metres
    width: float  # extent along the tipping direction (the lever of gravity is half of it), metres
    height: float  # current height of the object, metres
    new_height: float  # height after the rotation, metres
    predicted: tuple[float, float, float, float]  # orientation after tipping 90 degrees
    edge_distance: float  # support edge to the sub-goal position, metres
    stop: Stop | None = None  # standing up: the fixture that holds the support edge (see adaptpnp.pivot)
    free_pivot: bool = False  # standing up: friction alone holds the support edge (no stop needed)

    angle: float = math.pi / 2  # the tipping rotation, radians (a box: 90 degrees; a mesh: between its poses)

    @property
    def balance_angle(self) -> float:
        """Tilt (radians) at which the centre of mass passes over the pivot (the support edge, or a stop's top edge)."""
        if self.stands_up and self.stop is not None:
            return self.stop.balance_angle(self.width, self.height)
        return math.atan2(self.width / 2, self.height / 2)

    @property
    def supported(self) -> bool:
        """Whether the move can be made: tipping down always; standing up with a stop or enough friction."""
        return not self.stands_up or self.stop is not None or self.free_pivot

    @property
    def stands_up(self) -> bool:
        """Whether the rotation raises the centre of mass (needs a support to pivot against)."""
        return self.new_height > self.height + 1e-3


def face_error(spec: ObjectSpec, q: tuple[float, ...], q_goal: tuple[float, ...]) -> float:
    """Angle (radians) between the body-frame up directions of two orientations, minimised over symmetries.

    0 when both rest on the same face (or symmetric equivalents), whatever their headings.
    """
    goal_up = up_in_body(q_goal)
    best = math.pi
    for g in spec.symmetries():
        up = up_in_body(quat_multiply(q, g))
        best = min(best, math.acos(float(np.clip(up @ goal_up, -1.0, 1.0))))
    return best


def tilt_from(q: tuple[float, ...], q0: tuple[float, ...]) -> float:
    """How far (radians) the body's up direction turned since ``q0``."""
    return math.acos(float(np.clip(up_in_body(q) @ up_in_body(q0), -1.0, 1.0)))


def tip_plans(spec: ObjectSpec, pose: Pose, subgoal: Pose, tolerance: float) -> list[TipPlan]:
    """Tipping moves that put the object on the sub-goal's face, support edge closest to the sub-goal first."""
    m = quat_to_matrix(pose.orientation)
    center = np.asarray(pose.position[:2], dtype=float)
    goal_xy = np.asarray(subgoal.position[:2], dtype=float)
    down_axis = int(np.argmax(np.abs(m[2, :])))
    height = float(spec.size[down_axis])
    out = []
    for axis in range(3):
        if axis == down_axis:
            continue
        horizontal = m[:2, axis]
        if np.linalg.norm(horizontal) < 0.7:
            continue
        for sign in (1.0, -1.0):
            u = sign * horizontal / np.linalg.norm(horizontal)
            tip_axis = np.array([-u[1], u[0], 0.0])  # z x u: tipping toward u
            predicted = quat_multiply(quat_from_axis_angle(tip_axis, math.pi / 2), pose.orientation)
            if face_error(spec, predicted, subgoal.orientation) > tolerance:
                continue
            width = float(spec.size[axis])
            edge_dir_axis = 3 - axis - down_axis
            edge = center + u * width / 2
            out.append(
                TipPlan(
                    direction=u,
                    axis=axis,
                    edge_point=edge,
                    push_point=center - u * width / 2,
                    face_width=float(spec.size[edge_dir_axis]),
                    width=width,
                    height=height,
                    new_height=width,
                    predicted=predicted,
                    edge_distance=float(np.linalg.norm(edge - goal_xy)),
                )
            )
    out.sort(key=lambda t: t.edge_distance)
    return out


def mesh_tip_plans(spec: ObjectSpec, pose: Pose, subgoal: Pose) -> list[TipPlan]:
    """The tipping move of a mesh onto the sub-goal's resting pose, from its contact shape's convex hull.

    ``width`` and ``height`` are twice the centre of mass's horizontal distance to the pivot and its height
    above the table, so :attr:`TipPlan.balance_angle` is where it passes over the pivot; ``new_height`` is
    twice its height in the sub-goal's pose (above ``height``: it stands up). Empty when the sub-goal's down
    direction points straight down or up now (no tipping direction) or the object has no mesh.
    """
    from adaptpnp.assets import contact_vertices, resting_height

    if spec.mesh is None:
        return []
    m = quat_to_matrix(pose.orientation)
    centre = np.asarray(pose.position, dtype=float)
    points = contact_vertices(spec.mesh) @ m.T + centre
    down_now = m @ -up_in_body(subgoal.orientation)  # the body direction that must point down, in the world now
    flat = np.array([down_now[0], down_now[1]])
    if np.linalg.norm(flat) < 0.05:
        return []
    u = flat / np.linalg.norm(flat)
    angle = math.acos(float(np.clip(-down_now[2], -1.0, 1.0)))
    tip_axis = np.array([-u[1], u[0], 0.0])  # z x u: tipping toward u
    predicted = quat_multiply(quat_from_axis_angle(tip_axis, angle), pose.orientation)
    low = points[points[:, 2] < points[:, 2].min() + 0.003]
    reach = low[:, :2] @ u
    edge = low[reach > reach.max() - 0.005, :2].mean(axis=0)
    along = (points[:, :2] - centre[:2]) @ u
    across = points[:, :2] @ np.array([-u[1], u[0]])
    lever = max(float((edge - centre[:2]) @ u), 1e-3)
    above = float(centre[2] - points[:, 2].min())
    return [
        TipPlan(
            direction=u,
            axis=-1,
            edge_point=edge,
            push_point=centre[:2] + u * float(along.min()),
            face_width=float(across.max() - across.min()),
            width=2 * lever,
            height=2 * above,
            new_height=2 * resting_height(spec.mesh, subgoal.orientation),
            predicted=predicted,
            edge_distance=float(np.linalg.norm(edge - np.asarray(subgoal.position[:2], dtype=float))),
            angle=angle,
        )
    ]
