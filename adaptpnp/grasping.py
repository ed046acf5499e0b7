"""A grasp planner in AnyGrasp's role: antipodal parallel-jaw grasps from an object's mesh, filtered and ranked.

Pipeline (every random draw is seeded):

1. **Mesh.** The object's box or cylinder is built with trimesh from its :class:`ObjectSpec` size and put
   at its current pose.
2. **Antipodal pairs.** Surface points with their outward normals are sampled; two points form a pair
   when the line between them lies inside both friction cones (half angle ``cone_deg``), i.e. the
   fingers squeezing along it would not slip. The pair's width must fit the 8 cm aperture less a margin.
3. **Gripper poses.** For each pair the hand's closing axis is the pair's line and the approach
   direction turns around it: top-down, angled and side approaches (never from below). Each pose is
   tried reaching 1.5 cm past the contact line (the contacts then sit in the middle of the finger
   pads) and, when that collides, with the contact line at the tool centre point.
4. **Collision filter.** A gripper proxy (palm, wrist and two fingers as boxes, opened to the width
   plus a clearance) is checked with ``getClosestPoints`` in a private pybullet client that holds copies
   of the table, the fixtures and every object, at the grasp pose and at the pre-grasp pose.
5. **IK filter.** The survivors, best first, are checked for a joint solution within the limits
   (:meth:`Arm.solve_ik`), until a few are feasible.
6. **Ranking** by approach preference (top-down, angled, side), distance of the grasp centre to the
   centre of mass, clearance and IK cost.

When nothing survives the result names the filter that removed the last candidates and why, e.g.
"no antipodal pair narrower than 6.0 cm: 'box' is 12.0 cm across" or "all 38 antipodal grasps collide
with the table: 'card' lies flush on it, 1.0 cm thick".
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pybullet as p
import trimesh

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.scene import BodySpec, SceneSpec, Shape
from adaptpnp.geometry import farthest_point_sampling, matrix_to_quat, quat_to_matrix
from adaptpnp.panda import FINGER_CENTER_Z_M, FINGER_HALF_EXTENTS_M, MAX_APERTURE_M, MotionError

#: Gripper proxy boxes in the tool-centre-point frame (x across the fingers, y along closing, z approach):
#: name -> (centre, half extents). The fingers are added per grasp at the opening width.
PALM_BOX = ((0.0, 0.0, -0.085), (0.035, 0.105, 0.05))
WRIST_BOX = ((0.0, 0.0, -0.19), (0.045, 0.045, 0.055))

APPROACH_RANK = {"top-down": 0, "angled": 1, "side": 2}


@dataclass(frozen=True)
class GraspConfig:
    """Tuning of the grasp planner."""

    samples: int = 400  # surface points
    cone_deg: float = 20.0  # friction cone half angle (finger 1.0 x object 0.5 acts as 0.5: atan 26.6 deg)
    margin_m: float = 0.015  # total aperture margin: usable width = 8 cm - margin
    clearance_m: float = 0.006  # opened fingers stand this far outside each contact
    collision_margin_m: float = 0.002  # proxy closer than this to anything counts as a collision
    max_pairs: int = 80  # pairs kept (spread out by farthest point sampling of their centres)
    approaches: int = 16  # approach directions around the grasp axis
    max_upward: float = 0.3  # approaches with a z component above this (from below) are skipped
    depth_offsets_m: tuple[float, ...] = (0.015, 0.0)  # how far the hand reaches past the contact line
    pregrasp_m: float = 0.08  # pre-grasp offset back along the approach
    ik_checks: int = 30  # IK attempts at most
    wanted: int = 4  # stop after this many feasible grasps
    ik_restarts: int = 2
    #: stop the collision filter once this many grasps are collision-free (None: check every pose); a
    #: feasibility check (the twin's next-skill ranking) needs a few, not the best of all
    enough_free: int | None = None
    #: end a gripper pose's collision check at its first hit, fingers first (the counts and the collision-free
    #: grasps are the same; a failure's message then names the body hit first, not the nearest): for checks
    #: that only count, like the twin's
    first_hit: bool = False


@dataclass(frozen=True)
class Grasp:
    """One feasible grasp: tool-centre-point pose, opening and why it ranks where it does."""

    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    width: float
    approach: tuple[float, float, float]  # unit world direction the hand moves in along its z axis
    kind: str  # "top-down", "angled" or "side"
    com_distance: float
    clearance: float
    ik_cost: float
    joints: tuple[float, ...]
    contacts: tuple[tuple[float, float, float], tuple[float, float, float]]

    def pregrasp(self, offset: float) -> tuple[float, float, float]:
        """Tool centre point ``offset`` metres back along the approach."""
        pre = np.asarray(self.position) - offset * np.asarray(self.approach)
        return (float(pre[0]), float(pre[1]), float(pre[2]))

    depth: float = 0.0

    def rank_key(self) -> tuple[float, ...]:
        """Sort key: approach preference, centre-of-mass distance (5 mm bins), depth, clearance, IK cost."""
        return (
            APPROACH_RANK[self.kind],
            round(self.com_distance / 0.005),
            -self.depth,
            -min(self.clearance, 0.02),
            self.ik_cost,
        )


@dataclass
class GraspResult:
    """Ranked grasps, or an empty list and the reason (``no_grasp_found``) with per-filter counts."""

    grasps: list[Grasp]
    reason: str = ""
    code: ErrorCode | None = None
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def found(self) -> bool:
        """Whether at least one grasp survived."""
        return bool(self.grasps)


def object_mesh(spec: BodySpec, pose: Pose) -> trimesh.Trimesh:
    """The body's collision shape as a trimesh at its pose."""
    if spec.mesh is not None:
        from adaptpnp.assets import mesh_files

        # the convex hull of the contact shape (its V-HACD pieces): contacts sampled on the visual mesh would lie
        # inside the pieces, and the fingers opened around them would start in collision
        m = spec.mesh
        _, collision = mesh_files(m.asset, m.vertices, m.faces, m.scale)
        mesh = trimesh.load(collision, force="mesh").convex_hull
    elif spec.shape is Shape.cylinder:
        mesh = trimesh.creation.cylinder(radius=spec.size[0] / 2, height=spec.size[2], sections=32)
    else:
        mesh = trimesh.creation.box(extents=spec.size)
    tf = np.eye(4)
    tf[:3, :3] = quat_to_matrix(pose.orientation)
    tf[:3, 3] = pose.position
    mesh.apply_transform(tf)
    return mesh


def antipodal_pairs(
    mesh: trimesh.Trimesh, *, samples: int, cone_deg: float, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Antipodal point pairs on a mesh: ``(points_a, points_b, widths, axes)``.

    ``axes`` (not normalised) is the mean squeeze direction of the two inward normals: for opposite flat
    faces it is their normal exactly, which the hand's closing axis is aligned with.

    A pair qualifies when the line between the points lies inside the friction cone around each
    point's inward normal.
    """
    pts, faces = trimesh.sample.sample_surface(mesh, samples, seed=seed)
    normals = mesh.face_normals[faces]
    d = pts[None, :, :] - pts[:, None, :]  # d[i, j] = p_j - p_i
    w = np.linalg.norm(d, axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = d / w[:, :, None]
    cos = math.cos(math.radians(cone_deg))
    at_i = -(u * normals[:, None, :]).sum(axis=2)  # angle between the line and p_i's inward normal
    at_j = (u * normals[None, :, :]).sum(axis=2)  # and p_j's inward normal (-n_j) against p_i - p_j
    ok = (at_i >= cos) & (at_j >= cos) & (w > 1e-4)
    ii, jj = np.nonzero(np.triu(ok, 1))
    return pts[ii], pts[jj], w[ii, jj], normals[jj] - normals[ii]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of two 3-vectors, the same arithmetic without its per-call overhead (it dominated here)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _perpendicular_basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = _cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    return e1, _cross(axis, e1)


def approach_kind(approach: np.ndarray) -> str:
    """Top-down within 20 degrees of straight down, angled up to 65 degrees, side beyond."""
    down = math.degrees(math.acos(float(np.clip(-approach[2], -1.0, 1.0))))
    if down <= 20.0:
        return "top-down"
    return "angled" if down <= 65.0 else "side"


def hand_orientation(approach: np.ndarray, closing: np.ndarray) -> tuple[float, float, float, float]:
    """Tool-centre-point orientation with z along the approach and y along the closing axis."""
    z = approach / np.linalg.norm(approach)
    y = closing - z * float(closing @ z)
    y /= np.linalg.norm(y)
    x = _cross(y, z)
    return matrix_to_quat(np.column_stack([x, y, z]))


class SceneCollider:
    """A private pybullet client with static copies of a scene's table, fixtures and objects.

    Used to check gripper proxies (and, in :mod:`services.executor.motion`, arm configurations)
    without touching the physics world.
    """

    def __init__(self, spec: SceneSpec, poses: dict[str, Pose], *, exclude: Sequence[str] = ()) -> None:
        self.client = p.connect(p.DIRECT)
        self.bodies: dict[str, int] = {}
        t = spec.table
        self.bodies["table"] = self._box(
            (t.center[0], t.center[1], t.height - t.thickness / 2),
            (0, 0, 0, 1),
            (t.size[0] / 2, t.size[1] / 2, t.thickness / 2),
        )
        for body in [*spec.fixtures, *spec.objects]:
            if body.name in exclude:
                continue
            pose = poses.get(body.name, body.pose)
            self.bodies[body.name] = self._shape(body, pose)
        self._proxies: dict[tuple[float, ...], int] = {}
        #: Axis-aligned bounds of the scene bodies: :meth:`distances` skips those farther than it probes.
        self._bounds = {name: self._aabb(b) for name, b in self.bodies.items()}

    def _aabb(self, body: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
        lo, hi = p.getAABB(body, physicsClientId=self.client)
        return tuple(lo), tuple(hi)

    def set_pose(self, name: str, pose: Pose) -> None:
        """Move a scene body (e.g. the object whose grasps are planned, to another candidate pose)."""
        bid = self.bodies[name]
        p.resetBasePositionAndOrientation(bid, list(pose.position), list(pose.orientation), physicsClientId=self.client)
        self._bounds[name] = self._aabb(bid)

    def _box(self, pos: Sequence[float], orn: Sequence[float], half: Sequence[float]) -> int:
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=list(half), physicsClientId=self.client)
        return p.createMultiBody(0.0, col, -1, list(pos), list(orn), physicsClientId=self.client)

    def _shape(self, body: BodySpec, pose: Pose) -> int:
        if body.mesh is not None:
            from adaptpnp.assets import mesh_files

            m = body.mesh
            _, collision = mesh_files(m.asset, m.vertices, m.faces, m.scale)
            col = p.createCollisionShape(p.GEOM_MESH, fileName=collision, physicsClientId=self.client)
            return p.createMultiBody(0.0, col, -1, pose.position, pose.orientation, physicsClientId=self.client)
        if body.shape is Shape.cylinder:
            col = p.createCollisionShape(
                p.GEOM_CYLINDER, radius=body.size[0] / 2, height=body.size[2], physicsClientId=self.client
            )
            return p.createMultiBody(0.0, col, -1, pose.position, pose.orientation, physicsClientId=self.client)
        return self._box(pose.position, pose.orientation, [s / 2 for s in body.size])

    def proxy(self, half: Sequence[float]) -> int:
        """A reusable box body of the given half extents (parked far away until placed)."""
        key = tuple(round(h, 5) for h in half)
        if key not in self._proxies:
            self._proxies[key] = self._box((0, 0, -10), (0, 0, 0, 1), key)
        return self._proxies[key]

    def place(self, body: int, pos: Sequence[float], orn: Sequence[float]) -> None:
        """Move a proxy body."""
        p.resetBasePositionAndOrientation(body, list(pos), list(orn), physicsClientId=self.client)

    def distances(self, body: int, *, within: float, first_below: float | None = None) -> dict[str, float]:
        """Closest distance from ``body`` to each scene body nearer than ``within`` (negative: penetration).

        Bodies whose bounds lie farther than ``within`` from the body's are not queried (they cannot be nearer).
        With ``first_below``, stops at the first body nearer than that.
        """
        out: dict[str, float] = {}
        (x0, y0, z0), (x1, y1, z1) = self._aabb(body)
        x0, y0, z0, x1, y1, z1 = x0 - within, y0 - within, z0 - within, x1 + within, y1 + within, z1 + within
        for name, bid in self.bodies.items():
            (bx0, by0, bz0), (bx1, by1, bz1) = self._bounds[name]
            if bx0 > x1 or by0 > y1 or bz0 > z1 or bx1 < x0 or by1 < y0 or bz1 < z0:
                continue
            pts = p.getClosestPoints(body, bid, distance=within, physicsClientId=self.client)
            if pts:
                out[name] = min(float(c[8]) for c in pts)
                if first_below is not None and out[name] < first_below:
                    break
        return out

    def close(self) -> None:
        """Disconnect the private client."""
        if self.client >= 0:
            try:
                p.disconnect(physicsClientId=self.client)
            finally:
                self.client = -1


def gripper_boxes(width: float, clearance: float) -> list[tuple[str, tuple[float, ...], tuple[float, ...]]]:
    """The proxy's boxes in the tool-centre-point frame for an opening of ``width + 2 clearance``."""
    hx, hy, hz = FINGER_HALF_EXTENTS_M
    off = width / 2 + clearance + hy
    return [
        ("palm", PALM_BOX[0], PALM_BOX[1]),
        ("wrist", WRIST_BOX[0], WRIST_BOX[1]),
        ("finger", (0.0, off, FINGER_CENTER_Z_M), (hx, hy, hz)),
        ("finger", (0.0, -off, FINGER_CENTER_Z_M), (hx, hy, hz)),
    ]


def _proxy_clearance(
    collider: SceneCollider,
    pos: np.ndarray,
    rot: np.ndarray,
    orn: Sequence[float],
    boxes: list[tuple[str, tuple[float, ...], tuple[float, ...]]],
    *,
    margin: float,
    probe: float,
    first_hit: bool = False,
) -> tuple[float, str | None]:
    """Smallest distance of the proxy to the scene (capped at ``probe``) and the body it hits, if any (with
    ``first_hit``: the first body found within ``margin``, fingers first, and the check ends there)."""
    best, hit = probe, None
    for _, centre, half in reversed(boxes) if first_hit else boxes:
        body = collider.proxy(half)
        collider.place(body, pos + rot @ np.asarray(centre), orn)
        found = collider.distances(body, within=probe, first_below=margin if first_hit else None)
        for name, dist in found.items():
            if dist < best:
                best = dist
                if dist < margin:
                    hit = name
        if first_hit and hit is not None:
            return best, hit
    return best, hit


def _describe_width(name: str, size: Sequence[float], widths: np.ndarray, usable: float) -> str:
    dims = " x ".join(f"{s * 100:.1f}" for s in size)
    return (
        f"no antipodal pair narrower than {usable * 100:.1f} cm (the {MAX_APERTURE_M * 100:.1f} cm aperture "
        f"less a margin): {name!r} is {float(widths.min()) * 100:.1f} cm across at its narrowest antipodal pair "
        f"(extents {dims} cm); make it graspable first, e.g. push it so part of it overhangs a table edge, "
        "or tip it onto a narrower side"
    )


def plan_grasps(
    spec: SceneSpec,
    name: str,
    poses: dict[str, Pose],
    *,
    ik: Callable[[Sequence[float], Sequence[float]], np.ndarray] | None = None,
    ik_cost: Callable[[np.ndarray], float] | None = None,
    config: GraspConfig | None = None,
    seed: int = 0,
    collider: SceneCollider | None = None,
) -> GraspResult:
    """Ranked feasible grasps of object ``name`` in a scene whose objects are at ``poses``.

    ``ik(position, orientation)`` returns joints or raises :class:`MotionError`; without it the IK
    filter is skipped (every collision-free grasp then counts as feasible with zero cost). ``collider``: a
    :class:`SceneCollider` of the scene with every body at ``poses`` to check in (the caller keeps and closes
    it; checking many poses of one object, it saves building one each time); default: one built and closed here.
    """
    cfg = config or GraspConfig()
    obj = spec.object(name)
    pose = poses.get(name, obj.pose)
    usable = MAX_APERTURE_M - cfg.margin_m
    mesh = object_mesh(obj, pose)
    a, b, widths, axes = antipodal_pairs(mesh, samples=cfg.samples, cone_deg=cfg.cone_deg, seed=seed)
    counts: dict[str, int] = {"antipodal_pairs": len(widths)}
    if len(widths) == 0:
        return GraspResult(
            [],
            f"no antipodal point pairs on {name!r} within a {cfg.cone_deg:.0f} degree friction cone",
            ErrorCode.no_grasp_found,
            counts,
        )
    narrow = widths <= usable
    counts["narrow_pairs"] = int(narrow.sum())
    if not narrow.any():
        return GraspResult([], _describe_width(name, obj.size, widths, usable), ErrorCode.no_grasp_found, counts)
    all_widths = widths
    a, b, widths, axes = a[narrow], b[narrow], widths[narrow], axes[narrow]
    centres = (a + b) / 2
    com = np.asarray(pose.position, dtype=float)
    near = np.argsort(np.linalg.norm(centres - com, axis=1))[: cfg.max_pairs // 2]
    spread = farthest_point_sampling(centres, cfg.max_pairs - len(near), seed=seed)
    keep = np.unique(np.concatenate([near, spread]))
    bottom = float(mesh.bounds[0][2])
    table_top = spec.table.height
    own_collider = collider is None
    collider = SceneCollider(spec, poses) if collider is None else collider
    try:
        poses_tried = 0
        hits: Counter[str] = Counter()
        free: list[tuple[tuple[float, ...], dict]] = []
        for k in keep:
            axis = axes[k] / np.linalg.norm(axes[k])
            e1, e2 = _perpendicular_basis(axis)
            boxes = gripper_boxes(float(widths[k]), cfg.clearance_m)
            down = np.array([0.0, 0.0, -1.0]) - axis * float(-axis[2])
            directions = [
                math.cos(2 * math.pi * t / cfg.approaches) * e1 + math.sin(2 * math.pi * t / cfg.approaches) * e2
                for t in range(cfg.approaches)
            ]
            if np.linalg.norm(down) > 0.3:  # the approach nearest straight down, exactly
                directions.insert(0, down / np.linalg.norm(down))
            for approach in directions:
                if approach[2] > cfg.max_upward:
                    continue
                kind = approach_kind(approach)
                orn = hand_orientation(approach, axis)
                rot = quat_to_matrix(orn)
                for depth in cfg.depth_offsets_m:
                    poses_tried += 1
                    tcp = centres[k] + depth * approach
                    clear, hit = _proxy_clearance(
                        collider,
                        tcp,
                        rot,
                        orn,
                        boxes,
                        margin=cfg.collision_margin_m,
                        probe=0.03,
                        first_hit=cfg.first_hit,
                    )
                    if hit is None:
                        pre = tcp - cfg.pregrasp_m * approach
                        _, hit = _proxy_clearance(
                            collider,
                            pre,
                            rot,
                            orn,
                            boxes,
                            margin=cfg.collision_margin_m,
                            probe=0.03,
                            first_hit=cfg.first_hit,
                        )
                    if hit is not None:
                        hits[hit] += 1
                        continue
                    info = {
                        "tcp": tcp,
                        "orn": orn,
                        "approach": approach,
                        "kind": kind,
                        "width": float(widths[k]),
                        "com": float(np.linalg.norm(centres[k] - com)),
                        "clear": clear,
                        "depth": depth,
                        "contacts": (tuple(map(float, a[k])), tuple(map(float, b[k]))),
                    }
                    pre_key = (APPROACH_RANK[kind], round(info["com"] / 0.005), -depth, -min(clear, 0.02))
                    free.append((pre_key, info))
                if cfg.enough_free is not None and len(free) >= cfg.enough_free:
                    break
            if cfg.enough_free is not None and len(free) >= cfg.enough_free:
                break
    finally:
        if own_collider:
            collider.close()
    counts["gripper_poses"] = poses_tried
    counts["collision_free"] = len(free)
    if not free:
        worst, n_worst = hits.most_common(1)[0] if hits else ("the scene", poses_tried)
        thickness = float(mesh.bounds[1][2] - mesh.bounds[0][2])
        why = ""
        if worst == "table" and bottom - table_top < 0.003:
            why = f": {name!r} lies flush on it, {thickness * 100:.1f} cm thick"
        elif worst == name:
            why = f": the palm or the fingers would run into {name!r} itself"
        wide = int((~narrow).sum())
        wide_note = ""
        if wide:
            wide_note = (
                f"; the other {wide} antipodal pairs are {float(all_widths[~narrow].min()) * 100:.1f} cm wide or "
                f"wider, beyond the usable {usable * 100:.1f} cm ({MAX_APERTURE_M * 100:.1f} cm aperture less a "
                f"{cfg.margin_m * 100:.1f} cm margin)"
            )
        if worst == "table":
            wide_note += "; make it graspable first, e.g. push it so part of it overhangs a table edge"
        others = ", ".join(f"{n} {c}" for n, c in hits.most_common() if n != worst)
        reason = (
            f"all {poses_tried} antipodal grasps ({len(keep)} pairs up to {float(widths[keep].max()) * 100:.1f} cm "
            f"wide) collide with the {worst if worst != name else 'object'}{why}"
            + (f" (first hits: {worst} {n_worst}, {others})" if others else "")
            + wide_note
        )
        return GraspResult([], reason, ErrorCode.no_grasp_found, counts)
    free.sort(key=lambda row: row[0])
    grasps: list[Grasp] = []
    ik_errors: Counter[str] = Counter()
    last_error = ""
    for _, info in free[: cfg.ik_checks]:
        joints: tuple[float, ...] = ()
        cost = 0.0
        if ik is not None:
            try:
                q = ik(tuple(info["tcp"]), info["orn"])
            except MotionError as exc:
                ik_errors[exc.code.value] += 1
                last_error = exc.message
                continue
            joints = tuple(float(v) for v in q)
            cost = float(ik_cost(q)) if ik_cost is not None else 0.0
        grasps.append(
            Grasp(
                position=tuple(float(v) for v in info["tcp"]),  # type: ignore[arg-type]
                orientation=info["orn"],
                width=info["width"],
                approach=tuple(float(v) for v in info["approach"]),  # type: ignore[arg-type]
                kind=info["kind"],
                com_distance=info["com"],
                clearance=float(info["clear"]),
                ik_cost=cost,
                joints=joints,
                contacts=info["contacts"],
                depth=info["depth"],
            )
        )
        if len(grasps) >= cfg.wanted:
            break
    counts["ik_feasible"] = len(grasps)
    if not grasps:
        tried = min(len(free), cfg.ik_checks)
        reason = (
            f"all {tried} collision-free grasps of {name!r} that were tried are out of the arm's reach or have no "
            f"joint solution within the limits ({', '.join(f'{k} {v}' for k, v in ik_errors.items())}); "
            f"last: {last_error}"
        )
        # every rejection was reach: the object is out of reach, which is what a reflector must hear
        only_reach = set(ik_errors) == {ErrorCode.out_of_reach.value}
        return GraspResult([], reason, ErrorCode.out_of_reach if only_reach else ErrorCode.no_grasp_found, counts)
    grasps.sort(key=lambda g: g.rank_key())
    return GraspResult(grasps, "", None, counts)


__all__ = [
    "Grasp",
    "GraspConfig",
    "GraspResult",
    "SceneCollider",
    "antipodal_pairs",
    "gripper_boxes",
    "hand_orientation",
    "object_mesh",
    "plan_grasps",
]
