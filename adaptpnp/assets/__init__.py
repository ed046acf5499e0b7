"""Mesh assets for scene objects: files that ship with ``pybullet_data`` (named, never copied), or inline meshes.

A mesh body's frame is its mesh's axis-aligned bounding-box centre (the mesh is shifted so), its ``size`` the
scaled bounding box: every bounding-box check of the contracts then sees the body's extent. Three files are
derived once per mesh (a content hash names them) in a cache directory (``ADAPTPNP_MESH_CACHE``, default
``$TMPDIR/adaptpnp-meshes``): the centred, scaled visual OBJ, and its convex decomposition from pybullet's V-HACD
(``p.vhacd``) for contact, or, for a mesh that is already convex, the mesh itself.

Resting poses are computed, not assumed: :func:`resting_poses` (trimesh's stable poses of the hull, the centre of
mass at the body origin as in pybullet), :func:`resting_height` (the contact shape's lowest point), used by the
scene validation and by the twin's samplers. pybullet reads OBJ files only: every mesh (an STL or GLB too) goes
through trimesh and is written as OBJ.
"""

from __future__ import annotations

import base64
import binascii
import functools
import hashlib
import io
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
import trimesh

from adaptpnp.geometry import matrix_to_quat, quat_to_matrix, with_heading

#: Friendly names of pybullet_data meshes (file, scale that makes it object-sized, an upright rotation's axis
#: angle about x in degrees: the duck and bunny are modelled y-up).
NAMED_ASSETS: dict[str, tuple[str, float, float]] = {
    "duck": ("duck_vhacd.obj", 0.06, 90.0),
    "bunny": ("bunny.obj", 0.05, 90.0),
    "teddy": ("teddy2_VHACD_CHs.obj", 0.08, 0.0),
    "stone": ("stone.obj", 0.2, 0.0),
}
#: Inline meshes are bounded so a request stays small.
MAX_INLINE_VERTICES = 5000
MAX_INLINE_FACES = 10000


class MeshError(ValueError):
    """A mesh that cannot be used (unknown asset, unreadable file, degenerate geometry)."""


def pybullet_data_dir() -> Path:
    import pybullet_data

    return Path(pybullet_data.getDataPath())


def asset_names() -> list[str]:
    """The named assets and the OBJ/STL files of pybullet_data that a spec may name."""
    files = sorted(f.name for f in pybullet_data_dir().iterdir() if f.suffix.lower() in (".obj", ".stl"))
    return sorted(NAMED_ASSETS) + files


def _raw_mesh(asset: str | None, vertices: list | None, faces: list | None, scale: float) -> trimesh.Trimesh:
    if asset is not None:
        fname, base_scale, tilt = NAMED_ASSETS.get(asset, (asset, 1.0, 0.0))
        path = pybullet_data_dir() / fname
        if "/" in asset or "\\" in asset or not path.is_file() or path.suffix.lower() not in (".obj", ".stl"):
            raise MeshError(f"no mesh asset {asset!r}; known: {', '.join(asset_names()[:40])}, ...")
        mesh = trimesh.load(path, force="mesh")
        mesh.apply_scale(base_scale)
        if tilt:
            mesh.apply_transform(trimesh.transformations.rotation_matrix(np.radians(tilt), (1, 0, 0)))
    else:
        if vertices is None or faces is None:
            raise MeshError("an inline mesh needs both 'vertices' and 'faces'")
        mesh = trimesh.Trimesh(vertices=np.asarray(vertices, dtype=float), faces=np.asarray(faces, dtype=int))
    mesh.apply_scale(scale)
    if len(mesh.faces) == 0 or not np.all(mesh.extents > 1e-4):
        raise MeshError("the mesh is degenerate: it has no faces or no extent along some axis")
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    return mesh


@functools.lru_cache(maxsize=64)
def _cached(key: str, asset: str | None, vertices: tuple | None, faces: tuple | None, scale: float) -> trimesh.Trimesh:
    return _raw_mesh(asset, list(vertices) if vertices else None, list(faces) if faces else None, scale)


def mesh_key(asset: str | None, vertices: list | None, faces: list | None, scale: float) -> str:
    """A content hash of a mesh reference (asset name or inline data) and its scale."""
    h = hashlib.sha256(repr((asset, vertices, faces, round(scale, 9))).encode())
    return h.hexdigest()[:20]


def load_mesh(asset: str | None, vertices: list | None, faces: list | None, scale: float) -> trimesh.Trimesh:
    """The mesh, scaled and centred on its bounding box (a copy: callers may transform it)."""
    key = mesh_key(asset, vertices, faces, scale)
    vt = tuple(tuple(v) for v in vertices) if vertices else None
    ft = tuple(tuple(f) for f in faces) if faces else None
    return _cached(key, asset, vt, ft, scale).copy()


def cache_dir() -> Path:
    d = Path(os.environ.get("ADAPTPNP_MESH_CACHE") or Path(tempfile.gettempdir()) / "adaptpnp-meshes")
    d.mkdir(parents=True, exist_ok=True)
    return d


def mesh_files(asset: str | None, vertices: list | None, faces: list | None, scale: float) -> tuple[str, str]:
    """Paths of the centred visual OBJ and of its convex decomposition for collision (made once, then cached)."""
    key = mesh_key(asset, vertices, faces, scale)
    visual = cache_dir() / f"{key}.obj"
    collision = cache_dir() / f"{key}_vhacd.obj"
    if not visual.is_file():
        mesh = load_mesh(asset, vertices, faces, scale)
        tmp = visual.with_suffix(f".{os.getpid()}.tmp.obj")
        mesh.export(tmp)
        tmp.replace(visual)  # atomic: concurrent workers never read a half-written file
    if not collision.is_file():
        mesh = load_mesh(asset, vertices, faces, scale)
        tmp = collision.with_suffix(f".{os.getpid()}.tmp.obj")
        if mesh.is_convex:
            mesh.export(tmp)
        else:
            import pybullet as p

            cid = p.connect(p.DIRECT)
            saved = os.dup(1)
            try:  # V-HACD prints its progress on the process's stdout: send it to /dev/null
                with open(os.devnull, "w") as null:
                    os.dup2(null.fileno(), 1)
                    log = cache_dir() / f"{key}_vhacd.log"
                    p.vhacd(str(visual), str(tmp), str(log), resolution=200000, physicsClientId=cid)
            finally:
                os.dup2(saved, 1)
                os.close(saved)
                p.disconnect(physicsClientId=cid)
            if not tmp.is_file():
                raise MeshError(f"V-HACD could not decompose the mesh {asset or 'inline'}")
        tmp.replace(collision)
    return str(visual), str(collision)


class MeshLike(Protocol):
    """What the helpers below read of a mesh reference (``adaptpnp.contracts.scene.MeshSpec`` is one)."""

    asset: str | None
    vertices: list | None
    faces: list | None
    scale: float


@dataclass(frozen=True)
class RestingPose:
    """One way a mesh body rests on a plane: its orientation (heading 0), its centre's height above the plane
    (from the contact shape), trimesh's estimate of how likely it comes to rest so, and how far it can be tipped
    before it falls over (the angle at its centre of mass from straight down to its support polygon's nearest
    edge; :data:`MIN_TIP_DEG`)."""

    orientation: tuple[float, float, float, float]
    height: float
    probability: float
    tip_deg: float = 90.0

    def up(self) -> np.ndarray:
        """World up in the body frame when resting so (which side is down)."""
        return quat_to_matrix(self.orientation)[2, :]


#: Two stable poses whose up directions (in the body frame) are closer than this are one resting pose.
SAME_REST_DEG = 10.0
#: A quasi-statically stable pose that tips over at less than this, or is less likely than MIN_REST_PROBABILITY, is
#: not a resting pose: in pybullet the stone stood on its rim (8% likely, 4.0 degrees from tipping) falls flat, and so
#: does the teddy on its back (0.3%, 7.1 degrees); every pose kept of duck, bunny, stone and teddy holds
#: (tests/sim/test_meshes.py).
MIN_TIP_DEG = 5.0
MIN_REST_PROBABILITY = 0.01
#: Contact points within this of the lowest one make up the support polygon.
SUPPORT_BAND_M = 0.001


def tip_angle_deg(points: np.ndarray, orientation: Sequence[float]) -> float:
    """How far a body with these contact points (body frame), resting at ``orientation`` with its centre of mass at
    its origin, can tip before it falls: atan(margin / height), the margin the distance from the centre's
    projection to the nearest edge of the support polygon (0 when it is outside or the polygon degenerate)."""
    world = points @ quat_to_matrix(orientation).T
    low = float(world[:, 2].min())
    support = world[world[:, 2] <= low + SUPPORT_BAND_M, :2]
    if len(support) < 3:
        return 0.0
    try:
        from scipy.spatial import ConvexHull

        hull = ConvexHull(support)
    except Exception:  # collinear support points (a body on an edge): no area, no margin
        return 0.0
    # hull.equations: n . x + d <= 0 inside, n a unit normal; the centre projects to (0, 0)
    margin = float(-hull.equations[:, 2].max())
    return float(np.degrees(np.arctan2(max(margin, 0.0), -low)))


def _ref(m: MeshLike) -> tuple[str, str | None, tuple | None, tuple | None, float]:
    vt = tuple(tuple(v) for v in m.vertices) if m.vertices else None
    ft = tuple(tuple(f) for f in m.faces) if m.faces else None
    return mesh_key(m.asset, m.vertices, m.faces, m.scale), m.asset, vt, ft, m.scale


@functools.lru_cache(maxsize=64)
def _contact_vertices(key: str, asset: str | None, vt: tuple | None, ft: tuple | None, scale: float) -> np.ndarray:
    _, collision = mesh_files(asset, list(vt) if vt else None, list(ft) if ft else None, scale)
    hull = trimesh.load(collision, force="mesh").convex_hull
    out = np.asarray(hull.vertices, dtype=float)
    out.setflags(write=False)
    return out


def contact_vertices(m: MeshLike) -> np.ndarray:
    """Vertices of the convex hull of the body's contact shape (its V-HACD pieces), in the body frame: the points
    that touch a plane or a box first (read-only)."""
    return _contact_vertices(*_ref(m))


@functools.lru_cache(maxsize=64)
def _hull_vertices(key: str, asset: str | None, vt: tuple | None, ft: tuple | None, scale: float) -> np.ndarray:
    out = np.asarray(_cached(key, asset, vt, ft, scale).convex_hull.vertices, dtype=float)
    out.setflags(write=False)
    return out


def hull_vertices(m: MeshLike) -> np.ndarray:
    """Vertices of the convex hull of the (visual) mesh, in the body frame: what the scene validation checks
    (read-only)."""
    return _hull_vertices(*_ref(m))


def resting_height(m: MeshLike, orientation: Sequence[float]) -> float:
    """Height of the body's centre above its lowest contact point at an orientation (any heading)."""
    z = contact_vertices(m) @ quat_to_matrix(orientation)[2, :]
    return float(-z.min())


@functools.lru_cache(maxsize=64)
def _resting_poses(key: str, asset: str | None, vt: tuple | None, ft: tuple | None, scale: float) -> tuple:
    hull = trimesh.convex.convex_hull(_contact_vertices(key, asset, vt, ft, scale))
    # the centre of mass is the body origin (the bounding-box centre): pybullet puts a base's inertial frame there
    transforms, probs = hull.compute_stable_poses(center_mass=np.zeros(3), n_samples=1, threshold=0.0)
    merged: list[list] = []  # [up, orientation, probability]
    for i in np.argsort(-np.asarray(probs), kind="stable"):
        rot = np.asarray(transforms[i])[:3, :3]
        up = rot[2, :]
        for row in merged:
            if float(np.dot(row[0], up)) > np.cos(np.radians(SAME_REST_DEG)):
                row[2] += float(probs[i])
                break
        else:
            merged.append([up, with_heading(matrix_to_quat(rot), 0.0), float(probs[i])])
    points = _contact_vertices(key, asset, vt, ft, scale)
    out = []
    for _, q, prob in merged:
        rest = RestingPose(q, float(-(points @ quat_to_matrix(q)[2, :]).min()), prob, tip_angle_deg(points, q))
        if rest.tip_deg >= MIN_TIP_DEG and rest.probability >= MIN_REST_PROBABILITY:
            out.append(rest)
    return tuple(sorted(out, key=lambda r: -r.probability))


def resting_poses(m: MeshLike) -> list[RestingPose]:
    """Every stable resting pose of the body on a plane (trimesh's quasi-static estimate on the convex hull of its
    contact shape, what pybullet simulates, centre of mass at the body origin), poses within :data:`SAME_REST_DEG`
    of each other merged, those tipping over at less than :data:`MIN_TIP_DEG` or less likely than
    :data:`MIN_REST_PROBABILITY` left out, most probable first."""
    return list(_resting_poses(*_ref(m)))


def nearest_resting(m: MeshLike, orientation: Sequence[float]) -> tuple[float, RestingPose]:
    """The resting pose whose down side is nearest the orientation's, and the angle between them (degrees)."""
    up = quat_to_matrix(orientation)[2, :]
    best = min(resting_poses(m), key=lambda r: -float(np.dot(r.up(), up)))
    return float(np.degrees(np.arccos(np.clip(np.dot(best.up(), up), -1.0, 1.0)))), best


def stable_poses(
    asset: str | None, vertices: list | None, faces: list | None, scale: float, n: int = 4
) -> list[tuple[np.ndarray, float]]:
    """The mesh's most probable resting poses on a plane (trimesh's quasi-static estimate): (4x4 transform of
    the centred mesh, probability), most probable first, at most ``n``."""
    mesh = load_mesh(asset, vertices, faces, scale)
    transforms, probs = mesh.compute_stable_poses(center_mass=np.zeros(3), n_samples=1, threshold=0.02)
    order = np.argsort(-np.asarray(probs))[:n]
    return [(np.asarray(transforms[i]), float(probs[i])) for i in order]


#: Formats an inline mesh file may have, and how trimesh names them.
MESH_FORMATS = ("obj", "stl", "glb")


def decode_mesh(data: str, fmt: str, encoding: str) -> tuple[list[list[float]], list[list[int]]]:
    """Vertices and triangles of an inline mesh file (OBJ, STL or GLB; base64, or text for OBJ and ASCII STL),
    all its geometry merged (a GLB's node transforms applied; glTF files are y-up: pose the body accordingly)."""
    if fmt not in MESH_FORMATS:
        raise MeshError(f"mesh format {fmt!r} is not one of {', '.join(MESH_FORMATS)}")
    if encoding == "base64":
        try:
            raw = base64.b64decode(data, validate=True)
        except (binascii.Error, ValueError):
            raise MeshError("the mesh 'data' is not valid base64") from None
    else:
        if fmt == "glb":
            raise MeshError("a GLB file is binary: send it with encoding 'base64'")
        raw = data.encode()
    try:
        mesh = trimesh.load(io.BytesIO(raw), file_type=fmt, force="mesh")
    except Exception as exc:  # trimesh raises many kinds on a malformed file
        raise MeshError(f"trimesh could not read the {fmt.upper()} data: {type(exc).__name__}: {exc}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshError(f"the {fmt.upper()} data holds no triangles")
    if len(mesh.vertices) > MAX_INLINE_VERTICES or len(mesh.faces) > MAX_INLINE_FACES:
        raise MeshError(
            f"the {fmt.upper()} mesh has {len(mesh.vertices)} vertices and {len(mesh.faces)} triangles (at most "
            f"{MAX_INLINE_VERTICES} and {MAX_INLINE_FACES}); simplify it first"
        )
    return np.asarray(mesh.vertices, dtype=float).tolist(), np.asarray(mesh.faces, dtype=int).tolist()


def world_hull(m: MeshLike, position: Sequence[float], orientation: Sequence[float]) -> np.ndarray:
    """The mesh's convex hull vertices at a pose, world frame."""
    return hull_vertices(m) @ quat_to_matrix(orientation).T + np.asarray(position, dtype=float)


def _axes(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Face normals and unique edge directions of the convex hull of points."""
    hull = trimesh.convex.convex_hull(points)
    edges = hull.vertices[hull.edges_unique[:, 1]] - hull.vertices[hull.edges_unique[:, 0]]
    edges = edges / np.linalg.norm(edges, axis=1, keepdims=True)
    return np.asarray(hull.face_normals, dtype=float), edges


def convex_depth(a: np.ndarray, b: np.ndarray) -> float:
    """Penetration depth of the convex hulls of two point sets (negative: the gap along a separating axis).

    The separating-axis test over the hulls' face normals and the cross products of their edge directions: the
    minimum of the projections' overlap over those axes, which is the minimum translation distance.
    """
    na, ea = _axes(a)
    nb, eb = _axes(b)
    cross = np.cross(ea[:, None, :], eb[None, :, :]).reshape(-1, 3)
    norms = np.linalg.norm(cross, axis=1)
    axes = np.concatenate([na, nb, cross[norms > 1e-6] / norms[norms > 1e-6, None]])
    pa, pb = a @ axes.T, b @ axes.T
    overlap = np.minimum(pa.max(axis=0) - pb.min(axis=0), pb.max(axis=0) - pa.min(axis=0))
    return float(overlap.min())
