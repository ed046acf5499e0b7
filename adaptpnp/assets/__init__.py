"""Mesh assets for scene objects: files that ship with ``pybullet_data`` (named, never copied), or inline meshes.

A mesh body's frame is its mesh's axis-aligned bounding-box centre (the mesh is shifted so), its ``size`` the
scaled bounding box: every bounding-box check of the contracts then sees the body's extent. Three files are
derived once per mesh (a content hash names them) in a cache directory (``ADAPTPNP_MESH_CACHE``, default
``$TMPDIR/adaptpnp-meshes``): the centred, scaled visual OBJ, and its convex decomposition from pybullet's V-HACD
(``p.vhacd``) for contact, or, for a mesh that is already convex, the mesh itself.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np
import trimesh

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


def stable_poses(
    asset: str | None, vertices: list | None, faces: list | None, scale: float, n: int = 4
) -> list[tuple[np.ndarray, float]]:
    """The mesh's most probable resting poses on a plane (trimesh's quasi-static estimate): (4x4 transform of
    the centred mesh, probability), most probable first, at most ``n``."""
    mesh = load_mesh(asset, vertices, faces, scale)
    transforms, probs = mesh.compute_stable_poses(n_samples=1, threshold=0.02)
    order = np.argsort(-np.asarray(probs))[:n]
    return [(np.asarray(transforms[i]), float(probs[i])) for i in order]
