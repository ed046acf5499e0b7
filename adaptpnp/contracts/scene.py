"""Scene specification: everything needed to build a world, in the twin, the executor or a real cell.

A scene spec is plain data. Benchmark tasks export one (``adaptpnp scene export``) and users
bring their own through ``POST /v1/tasks`` with ``{"scene": {"spec": {...}}}``.
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from adaptpnp.contracts.common import Contract, FiniteFloat, Pose
from adaptpnp.geometry import box_corners, box_symmetries, cylinder_symmetries

PositiveLength = Annotated[float, Field(gt=0.0, le=5.0, allow_inf_nan=False)]
RGBA = tuple[
    Annotated[float, Field(ge=0, le=1)],
    Annotated[float, Field(ge=0, le=1)],
    Annotated[float, Field(ge=0, le=1)],
    Annotated[float, Field(ge=0, le=1)],
]

#: How far (metres) an object may dip below the table top before the scene is rejected.
PENETRATION_TOLERANCE_M = 0.002
#: How deep (metres) two bodies may interpenetrate before the scene is rejected (touching is fine).
OVERLAP_TOLERANCE_M = 0.003
#: How high (metres) above the table top a movable object's lowest point may start.
MAX_START_HEIGHT_M = 1.0


class Shape(StrEnum):
    """Collision shapes: primitives, or a mesh (``BodySpec.mesh``)."""

    box = "box"
    cylinder = "cylinder"
    mesh = "mesh"


#: How far (metres) a mesh's scaled bounding box may disagree with its body's ``size``.
MESH_SIZE_TOLERANCE_M = 0.001
#: Longest inline mesh file ('data', base64 or text), characters.
MAX_MESH_DATA_CHARS = 4_000_000


class MeshSpec(Contract):
    """A triangle mesh: a named asset that ships with pybullet_data (``GET``-able list: ``adaptpnp.assets``), or
    inline vertices and faces. The body frame is the mesh's bounding-box centre (the mesh is shifted so)."""

    asset: str | None = Field(
        default=None,
        pattern=r"^[A-Za-z0-9_.-]{1,64}$",
        description="A named asset ('duck', 'bunny', 'teddy', 'stone': object-sized and upright) or an OBJ/STL file "
        "name in pybullet_data (its own units and axes).",
    )
    vertices: list[tuple[FiniteFloat, FiniteFloat, FiniteFloat]] | None = Field(
        default=None, max_length=5000, description="Inline mesh: vertex positions in the mesh's units."
    )
    faces: list[tuple[int, int, int]] | None = Field(
        default=None, max_length=10000, description="Inline mesh: triangles as indices into 'vertices'."
    )
    scale: Annotated[float, Field(gt=0.0, le=100.0, allow_inf_nan=False)] = Field(
        default=1.0, description="Uniform scale applied to the mesh (after a named asset's own)."
    )
    data: str | None = Field(
        default=None,
        max_length=MAX_MESH_DATA_CHARS,
        description="Inline mesh file (OBJ, STL or GLB; see 'format' and 'encoding'), read with trimesh when the "
        "spec is validated and replaced by its 'vertices' and 'faces' (the stored spec carries those). A GLB's "
        "geometry is merged with its node transforms applied; glTF is y-up, so pose the body accordingly.",
    )
    format: Literal["obj", "stl", "glb"] | None = Field(
        default=None, description="File format of 'data' (required with it)."
    )
    encoding: Literal["base64", "text"] = Field(
        default="base64", description="How 'data' is encoded: base64 (any format), or text (OBJ, ASCII STL)."
    )

    @model_validator(mode="before")
    @classmethod
    def _decode_data(cls, raw: object) -> object:
        if not isinstance(raw, dict) or raw.get("data") is None:
            return raw
        if raw.get("vertices") is not None or raw.get("faces") is not None or raw.get("asset") is not None:
            raise ValueError("a mesh needs exactly one of 'asset', inline 'vertices' + 'faces' and 'data'")
        if raw.get("format") is None:
            raise ValueError("mesh 'data' needs its 'format' ('obj', 'stl' or 'glb')")
        from adaptpnp.assets import MeshError, decode_mesh

        data = raw["data"]
        if not isinstance(data, str) or len(data) > MAX_MESH_DATA_CHARS:
            raise ValueError(f"mesh 'data' must be a string of at most {MAX_MESH_DATA_CHARS} characters")
        try:
            vertices, faces = decode_mesh(data, str(raw["format"]), str(raw.get("encoding", "base64")))
        except MeshError as exc:
            raise ValueError(str(exc)) from None
        out = {k: v for k, v in raw.items() if k not in ("data", "format", "encoding")}
        return {**out, "vertices": vertices, "faces": faces}

    @model_validator(mode="after")
    def _one_source(self) -> MeshSpec:
        if (self.asset is None) == (self.vertices is None and self.faces is None):
            raise ValueError("a mesh needs exactly one of 'asset', inline 'vertices' + 'faces' and 'data'")
        if self.faces is not None and self.vertices is not None:
            n = len(self.vertices)
            if any(not 0 <= i < n for f in self.faces for i in f):
                raise ValueError(f"mesh faces index vertices outside 0..{n - 1}")
        return self

    def load(self):  # -> trimesh.Trimesh
        """The mesh, scaled and centred on its bounding box (trimesh)."""
        from adaptpnp.assets import load_mesh

        return load_mesh(self.asset, self.vertices, self.faces, self.scale)


class RobotModel(StrEnum):
    """Arms the executor knows (URDFs from ``pybullet_data``)."""

    panda = "panda"


class RobotSpec(Contract):
    """The arm and where its base stands."""

    model: RobotModel = Field(default=RobotModel.panda, description="Arm model.")
    base_pose: Pose = Field(
        default_factory=lambda: Pose(position=(0.0, 0.0, 0.0)),
        description="Pose of the arm's base link in the world frame.",
    )


#: Torsional and rolling friction are lengths in pybullet (a contact patch's radius, a lever): a few millimetres
#: model a rubber foot or a soft roller; values above 0.1 m are no physical contact.
SpinningFriction = Annotated[float, Field(ge=0.0, le=0.1, allow_inf_nan=False)]
RollingFriction = Annotated[float, Field(ge=0.0, le=0.1, allow_inf_nan=False)]
Restitution = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]


class TableSpec(Contract):
    """A rectangular table whose top surface is the support plane of the scene."""

    center: tuple[FiniteFloat, FiniteFloat] = Field(
        default=(0.5, 0.0), description="World (x, y) of the table top's centre, metres."
    )
    size: tuple[PositiveLength, PositiveLength] = Field(
        default=(1.0, 1.2), description="Extent of the table top along world x and y, metres."
    )
    height: Annotated[float, Field(ge=0.0, le=2.0, allow_inf_nan=False)] = Field(
        default=0.0, description="World z of the table top, metres."
    )
    thickness: PositiveLength = Field(default=0.05, description="Thickness of the table slab, metres.")
    friction: Annotated[float, Field(ge=0.0, le=5.0)] = Field(
        default=0.5, description="Lateral friction coefficient (pybullet multiplies the two bodies' values)."
    )
    spinning_friction: SpinningFriction = Field(
        default=0.0, description="Torsional friction about the contact normal, metres (pybullet's spinningFriction)."
    )
    rolling_friction: RollingFriction = Field(
        default=0.0, description="Rolling resistance, metres (pybullet's rollingFriction; 0: a ball rolls freely)."
    )
    restitution: Restitution = Field(
        default=0.0, description="Bounciness in [0, 1] (a contact bounces with the product of both bodies' values)."
    )


class BoxPart(Contract):
    """One box of a compound rigid body (e.g. the shaft or the blade of an L-shaped hook), in the body frame."""

    size: tuple[PositiveLength, PositiveLength, PositiveLength] = Field(
        description="Full extents of the box along its own x, y, z axes, metres."
    )
    pose: Pose = Field(
        default_factory=lambda: Pose(position=(0.0, 0.0, 0.0)),
        description="Pose of the box's centre in the body frame (not the world frame).",
    )


#: How far (metres) the parts' bounding box may disagree with a compound body's ``size`` and centre.
PARTS_BOUNDS_TOLERANCE_M = 0.001


class BodySpec(Contract):
    """A rigid body: its shape, size and pose; optionally a compound of boxes (``parts``)."""

    name: str = Field(pattern=r"^[a-z][a-z0-9_]{0,31}$", description="Unique name, lower-case snake_case.")
    shape: Shape = Field(default=Shape.box, description="Collision shape.")
    size: tuple[PositiveLength, PositiveLength, PositiveLength] = Field(
        description="Full extents along the body's x, y, z axes, metres (a cylinder: diameter, diameter, height)."
    )
    pose: Pose = Field(description="Pose of the body's centre in the world frame.")
    friction: Annotated[float, Field(ge=0.0, le=5.0)] = Field(default=0.5, description="Lateral friction coefficient.")
    spinning_friction: SpinningFriction = Field(
        default=0.0,
        description="Torsional friction about the contact normal, metres (pybullet's spinningFriction; a contact "
        "takes this body's value times the other's lateral friction, plus the other way round).",
    )
    rolling_friction: RollingFriction = Field(
        default=0.0,
        description="Rolling resistance, metres (pybullet's rollingFriction, combined like spinning friction): "
        "what stops a cylinder or a rounded mesh rolling on; 0 rolls freely.",
    )
    restitution: Restitution = Field(
        default=0.0,
        description="Bounciness in [0, 1]; a contact bounces with the product of the two bodies' values (set the "
        "table's too for an object to bounce on it). 0: impacts are plastic, as in every benchmark scene.",
    )
    color: RGBA = Field(default=(0.6, 0.6, 0.6, 1.0), description="RGBA colour in [0, 1].")
    mesh: MeshSpec | None = Field(
        default=None,
        description="With shape 'mesh': the mesh (its contact shape is its V-HACD convex decomposition); 'size' "
        "must be its scaled bounding box (the error says the right one).",
    )
    parts: list[BoxPart] | None = Field(
        default=None,
        min_length=1,
        max_length=8,
        description="Boxes making up a compound rigid body (e.g. an L-shaped hook), posed in the body frame; "
        "'shape' must then be 'box' and 'size' the parts' bounding box, which must be centred on the body "
        "origin (so every bounding-box check sees the compound's extent). None: a single box or cylinder.",
    )

    @model_validator(mode="after")
    def _parts_bounds(self) -> BodySpec:
        if (self.shape is Shape.mesh) != (self.mesh is not None):
            raise ValueError(f"{self.name!r}: give 'mesh' exactly when shape is 'mesh'")
        if self.mesh is not None:
            from adaptpnp.assets import MeshError

            try:
                extents = np.asarray(self.mesh.load().extents)
            except (MeshError, ValueError, IndexError) as exc:
                raise ValueError(f"{self.name!r}: {exc}") from None
            if np.any(np.abs(extents - np.asarray(self.size)) > MESH_SIZE_TOLERANCE_M):
                raise ValueError(
                    f"{self.name!r}: the mesh's bounding box is ({extents[0]:.4f}, {extents[1]:.4f}, "
                    f"{extents[2]:.4f}) m; set 'size' to that"
                )
        if self.parts is None:
            return self
        if self.shape is not Shape.box:
            raise ValueError(
                f"{self.name!r}: a compound body ('parts') must have shape 'box', not {self.shape.value!r}"
            )
        with np.errstate(over="ignore", invalid="ignore"):
            corners = np.concatenate([box_corners(pt.pose.position, pt.pose.orientation, pt.size) for pt in self.parts])
            lo, hi = corners.min(axis=0), corners.max(axis=0)
            size, center = hi - lo, (hi + lo) / 2
        if not (np.all(np.isfinite(size)) and np.all(np.isfinite(center))):
            raise ValueError(f"{self.name!r}: the parts lie too far from the body origin to bound them")
        if np.any(np.abs(center) > PARTS_BOUNDS_TOLERANCE_M) or np.any(
            np.abs(size - np.asarray(self.size)) > PARTS_BOUNDS_TOLERANCE_M
        ):
            raise ValueError(
                f"{self.name!r}: the parts' bounding box has size ({size[0]:.4f}, {size[1]:.4f}, {size[2]:.4f}) m "
                f"centred at ({center[0]:.4f}, {center[1]:.4f}, {center[2]:.4f}) m in the body frame; set 'size' "
                "to that size and shift every part by minus that centre so the box is centred on the body origin"
            )
        return self

    def symmetries(self) -> list[tuple[float, float, float, float]]:
        """Body-frame rotations that leave the shape unchanged, for symmetry-aware orientation error."""
        if self.parts is not None or self.mesh is not None:
            return [(0.0, 0.0, 0.0, 1.0)]  # a compound (hook, T-bar) or a mesh is taken as asymmetric
        if self.shape is Shape.cylinder:
            return cylinder_symmetries()
        return box_symmetries(self.size)


class FixtureSpec(BodySpec):
    """A static body (wall, shelf, ramp, ...): never moves, infinite mass."""


class ObjectSpec(BodySpec):
    """A movable object."""

    mass: Annotated[float, Field(gt=0.0, le=50.0, allow_inf_nan=False)] = Field(description="Mass in kilograms.")


class CameraIntrinsics(Contract):
    """Pinhole intrinsics in pixels."""

    width: int = Field(default=640, gt=0, le=4096, description="Image width in pixels.")
    height: int = Field(default=480, gt=0, le=4096, description="Image height in pixels.")
    fx: Annotated[float, Field(gt=0, allow_inf_nan=False)] = Field(
        default=554.0, description="Focal length x, px (554 at 640 px wide: a 60-degree horizontal field of view)."
    )
    fy: Annotated[float, Field(gt=0, allow_inf_nan=False)] = Field(default=554.0, description="Focal length y, px.")
    cx: FiniteFloat = Field(default=319.5, description="Principal point x, px (the image centre by default).")
    cy: FiniteFloat = Field(default=239.5, description="Principal point y, px.")
    near: Annotated[float, Field(gt=0, allow_inf_nan=False)] = Field(default=0.05, description="Near clip, metres.")
    far: Annotated[float, Field(gt=0, allow_inf_nan=False)] = Field(default=5.0, description="Far clip, metres.")

    @model_validator(mode="after")
    def _clip(self) -> CameraIntrinsics:
        if self.far <= self.near:
            raise ValueError("camera far clip must be greater than the near clip")
        return self


class CameraSpec(Contract):
    """The observation camera: intrinsics and extrinsics.

    The extrinsics are the camera-to-world pose in the OpenCV convention: camera x right,
    y down, z along the optical axis.
    """

    intrinsics: CameraIntrinsics = Field(default_factory=CameraIntrinsics, description="Pinhole intrinsics.")
    extrinsics: Pose = Field(description="Camera-to-world pose (OpenCV camera frame: x right, y down, z forward).")


class Region(Contract):
    """An axis-aligned box region in the world frame."""

    center: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(description="Centre (x, y, z), metres.")
    half_extents: tuple[PositiveLength, PositiveLength, PositiveLength] = Field(
        description="Half extents along world x, y, z, metres."
    )

    def contains(self, point: tuple[float, float, float] | list[float]) -> bool:
        """Whether a world point lies inside the region."""
        return all(abs(p - c) <= h for p, c, h in zip(point, self.center, self.half_extents, strict=True))


class Tolerances(Contract):
    """Success thresholds for alignment tasks."""

    position_m: Annotated[float, Field(gt=0.0, le=1.0)] = Field(
        default=0.03, description="Maximum distance between object centre and target centre, metres."
    )
    orientation_deg: Annotated[float, Field(gt=0.0, le=180.0)] = Field(
        default=10.0,
        description="Maximum geodesic orientation error, degrees, minimised over the object's symmetries.",
    )


class TargetSpec(Contract):
    """Where an object must end up: a 6D pose (alignment) or a region (tool tasks)."""

    object: str = Field(description="Name of the movable object the target is for.")
    pose: Pose | None = Field(default=None, description="Target 6D pose; give exactly one of pose and region.")
    region: Region | None = Field(default=None, description="Target region the object's centre must lie in.")
    tolerances: Tolerances = Field(default_factory=Tolerances, description="Success thresholds for a pose target.")

    @model_validator(mode="after")
    def _one_of(self) -> TargetSpec:
        if (self.pose is None) == (self.region is None):
            raise ValueError("target needs exactly one of 'pose' and 'region'")
        return self


class SceneSpec(Contract):
    """A complete scene: arm, table, static fixtures, movable objects, camera and target."""

    name: str = Field(default="custom", max_length=64, description="Human name of the scene.")
    kind: Literal["alignment", "extrinsic_dexterity", "tool_use", "custom"] = Field(
        default="custom", description="Task family, as in the paper's Table I."
    )
    robot: RobotSpec = Field(default_factory=RobotSpec, description="The arm.")
    table: TableSpec = Field(default_factory=TableSpec, description="The support table.")
    fixtures: list[FixtureSpec] = Field(default_factory=list, max_length=32, description="Static bodies.")
    objects: list[ObjectSpec] = Field(min_length=1, max_length=16, description="Movable objects.")
    camera: CameraSpec = Field(
        description="The observation camera: the image planners see, grounding pixels are picked in and depth is "
        "back-projected from, and the view the twin renders its candidates from. The benchmark tasks look at the "
        "workspace from the side opposite the arm at an angle (adaptpnp.camera.oblique_camera)."
    )
    top_camera: CameraSpec | None = Field(
        default=None,
        description="An optional second camera, straight down over the table: its image is sent beside the main "
        "one, and a grounding pixel may be picked in it where the main view does not see a place (behind a "
        "fixture). None: one view only.",
    )
    target: TargetSpec = Field(description="The goal.")

    @model_validator(mode="after")
    def _consistent(self) -> SceneSpec:
        names = [b.name for b in self.fixtures] + [o.name for o in self.objects]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"body names must be unique; repeated: {', '.join(dupes)}")
        if "table" in names:
            raise ValueError("'table' is reserved for the support table; rename that body")
        if self.target.object not in {o.name for o in self.objects}:
            raise ValueError(
                f"target object {self.target.object!r} is not one of the movable objects "
                f"({', '.join(o.name for o in self.objects)})"
            )
        top = self.table.height
        cx, cy = self.table.center
        hx, hy = self.table.size[0] / 2, self.table.size[1] / 2
        for body in [*self.fixtures, *self.objects]:
            corners = body_points(body)
            over_table = (
                corners[:, 0].max() > cx - hx
                and corners[:, 0].min() < cx + hx
                and corners[:, 1].max() > cy - hy
                and corners[:, 1].min() < cy + hy
            )
            lowest = float(corners[:, 2].min())
            if (
                over_table
                and lowest < top - PENETRATION_TOLERANCE_M
                and float(corners[:, 2].max()) > top - self.table.thickness
            ):
                raise ValueError(
                    f"{body.name!r} reaches {1000 * (top - lowest):.1f} mm into the table (top at z={top:.3f} m); "
                    "raise it so its lowest point is at or above the table top"
                )
        for obj in self.objects:
            x, y, _ = obj.pose.position
            lowest = float(body_points(obj)[:, 2].min())
            if not (abs(x - cx) <= hx and abs(y - cy) <= hy):
                raise ValueError(
                    f"object {obj.name!r} at (x={x:.3f}, y={y:.3f}) m is not over the table (x {cx - hx:.3f}..."
                    f"{cx + hx:.3f}, y {cy - hy:.3f}...{cy + hy:.3f} m); move its centre onto the table top"
                )
            if lowest < top - PENETRATION_TOLERANCE_M:
                raise ValueError(
                    f"object {obj.name!r} has its lowest point at z={lowest:.3f} m, below the table top "
                    f"(z={top:.3f} m); raise it to rest on the table"
                )
            if lowest > top + MAX_START_HEIGHT_M:
                raise ValueError(
                    f"object {obj.name!r} starts {lowest - top:.2f} m above the table top (at most "
                    f"{MAX_START_HEIGHT_M:.1f} m); lower it onto the table or a fixture"
                )
        bodies: list[BodySpec] = [*self.fixtures, *self.objects]
        for i, a in enumerate(bodies):
            for b in bodies[i + 1 :]:
                if isinstance(a, FixtureSpec) and isinstance(b, FixtureSpec):
                    continue  # fixtures are static: an overlap between two of them is the user's modelling choice
                depth = body_penetration(a, b)
                if depth > OVERLAP_TOLERANCE_M:
                    kind_a = "fixture" if isinstance(a, FixtureSpec) else "object"
                    kind_b = "fixture" if isinstance(b, FixtureSpec) else "object"
                    raise ValueError(
                        f"{kind_a} {a.name!r} and {kind_b} {b.name!r} overlap by {1000 * depth:.1f} mm (at most "
                        f"{1000 * OVERLAP_TOLERANCE_M:.0f} mm); move them apart so they at most touch"
                    )
        return self

    def object(self, name: str) -> ObjectSpec:
        """The movable object called ``name``; ``KeyError`` with the known names otherwise."""
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(f"no movable object {name!r}; the scene has {', '.join(o.name for o in self.objects)}")

    def body_names(self) -> list[str]:
        """Names of all fixtures and movable objects."""
        return [b.name for b in self.fixtures] + [o.name for o in self.objects]


def with_canonical_box_axes(spec: SceneSpec) -> SceneSpec:
    """The spec with every plain box relabelled into the benchmark's body-axis convention (:func:`canonical_box_axes`).

    Applied where a user's scene enters (``CustomScene``, the body of POST /v1/tasks), never to the specs the
    services build from each other mid-episode: those carry objects at their current poses (a book tipped onto
    its side), whose frame must stay the one the episode started with.
    """
    objects, target = list(spec.objects), spec.target
    for i, obj in enumerate(objects):
        relabel = canonical_box_axes(obj)
        if relabel is None:
            continue
        size, perm = relabel
        objects[i] = obj.model_copy(update={"size": size, "pose": _relabel_pose(obj.pose, perm)})
        if target.object == obj.name and target.pose is not None:
            target = target.model_copy(update={"pose": _relabel_pose(target.pose, perm)})
    if objects == list(spec.objects):
        return spec
    return spec.model_copy(update={"objects": objects, "target": target})


#: A mesh object (or its target pose) whose lowest point is within this of the table top rests on the table: its
#: orientation must be one of its stable resting poses (:func:`check_mesh_rests`).
MESH_REST_GAP_M = 0.01
#: How far (degrees) the down side of a mesh resting on the table may be from that of its nearest stable pose.
MESH_REST_TOLERANCE_DEG = 10.0


def check_mesh_rests(spec: SceneSpec) -> None:
    """``ValueError`` when a mesh object, or the target pose of one, stands on the table in an orientation it cannot
    rest in: its down side more than :data:`MESH_REST_TOLERANCE_DEG` from every stable resting pose trimesh finds
    (:func:`adaptpnp.assets.resting_poses`). The message lists the nearest poses at the given heading, with the
    centre's height above the table. A mesh that starts higher than :data:`MESH_REST_GAP_M` above the table, or
    near a fixture (leaning on it), is not checked: it settles where physics puts it.

    Applied where a user's scene enters (``CustomScene``), like :func:`with_canonical_box_axes`: mid-episode specs
    carry objects held in the gripper.
    """
    from adaptpnp.assets import nearest_resting, resting_poses
    from adaptpnp.geometry import heading_of, with_heading

    top = spec.table.height
    for obj in spec.objects:
        if obj.mesh is None:
            continue
        poses = [("object", obj.pose)]
        if spec.target.object == obj.name and spec.target.pose is not None:
            poses.append(("target pose of", spec.target.pose))
        for what, pose in poses:
            body = obj.model_copy(update={"pose": pose})
            if float(body_points(body)[:, 2].min()) > top + MESH_REST_GAP_M:
                continue
            if any(body_penetration(body, f) > -0.005 for f in spec.fixtures):
                continue
            angle, _ = nearest_resting(obj.mesh, pose.orientation)
            if angle <= MESH_REST_TOLERANCE_DEG:
                continue
            yaw = heading_of(pose.orientation)
            options = "; ".join(
                f"orientation ({', '.join(f'{c:.4f}' for c in with_heading(r.orientation, yaw))}) with its centre "
                f"{r.height:.4f} m above the table ({100 * r.probability:.0f}%)"
                for r in resting_poses(obj.mesh)[:3]
            )
            raise ValueError(
                f"{what} {obj.name!r} (a mesh) stands on the table in an orientation it cannot rest in: its down side "
                f"is {angle:.0f} deg from the nearest of its stable resting poses (at most "
                f"{MESH_REST_TOLERANCE_DEG:.0f}); the most probable ones, at its heading: {options}"
            )


def canonical_box_axes(obj: BodySpec) -> tuple[tuple[float, float, float], np.ndarray] | None:
    """How to relabel a plain box's body axes into the benchmark's convention, or None when it already is.

    The convention (what the eight tasks use, and what planner facts and skills read): body x is the longest
    axis; body z is the other axis nearest world up (pointing up). A box standing on end (its longest axis up)
    is left as given: the tasks use both orders of its other two axes. A box described with its axes in another
    order (a card with its thin axis along body y, say) is the same physical box: it is relabelled by a proper
    rotation P of the body frame (a multiple of 90 degrees about body axes), size permuted, pose and target
    pose right-multiplied by P.
    Returns the new size and P (old body frame from new), or None for boxes already in order, cylinders,
    compounds and meshes; applying it twice changes nothing.
    """
    from adaptpnp.geometry import quat_to_matrix

    if obj.shape is not Shape.box or obj.parts is not None:
        return None
    size = np.asarray(obj.size, dtype=float)
    m = quat_to_matrix(obj.pose.orientation)
    up = np.abs(m[2, :])
    eps = 1e-6
    ix = 0 if size[0] >= size.max() - eps else int(np.argmax(size))
    rest = [k for k in range(3) if k != ix]
    if up[ix] >= up.max() - eps:
        return None  # standing on end: the tasks use both orders of the other two axes (Box: z thinnest; Book: y)
    iz = max(rest, key=lambda k: (up[k], k == 2))
    if (ix, iz) == (0, 2) and not m[2, 2] < -0.5:
        return None  # in order, and body z is not pointing down
    e = np.eye(3)
    vx = e[ix]
    vz = e[iz] * (1.0 if m[2, iz] >= 0 else -1.0)  # new z points up (in the old body frame's terms)
    vy = np.cross(vz, vx)
    perm = np.stack([vx, vy, vz], axis=1)  # columns: the new body axes in the old body frame
    iy = 3 - ix - iz
    return (float(size[ix]), float(size[iy]), float(size[iz])), perm


def _relabel_pose(pose: Pose, perm: np.ndarray) -> Pose:
    """The same pose with the body frame relabelled by ``perm`` (old body frame from new)."""
    from adaptpnp.geometry import matrix_to_quat, quat_to_matrix

    return Pose(position=pose.position, orientation=matrix_to_quat(quat_to_matrix(pose.orientation) @ perm))


def _convex_boxes(body: BodySpec) -> list[list[tuple[np.ndarray, np.ndarray, np.ndarray]]]:
    """The body as a union of convex pieces, each the intersection of world boxes (centre, axes, half extents).

    A compound is its parts; a cylinder is its bounding box intersected with that box turned 45 degrees about
    the cylinder's axis (an octagonal prism, at most 8% wider than the cylinder); a box is itself.
    """
    from adaptpnp.geometry import quat_multiply, quat_to_matrix

    centre = np.asarray(body.pose.position, dtype=float)
    rot = quat_to_matrix(body.pose.orientation)
    if body.parts is not None:
        pieces = []
        for part in body.parts:
            pr = quat_to_matrix(part.pose.orientation)
            pieces.append([(centre + rot @ np.asarray(part.pose.position), rot @ pr, np.asarray(part.size) / 2)])
        return pieces
    half = np.asarray(body.size, dtype=float) / 2
    boxes = [(centre, rot, half)]
    if body.shape is Shape.cylinder:
        turn = quat_to_matrix(
            quat_multiply(body.pose.orientation, (0.0, 0.0, math.sin(math.pi / 8), math.cos(math.pi / 8)))
        )
        boxes.append((centre, turn, half))
    return [boxes]


def _box_depth(a: tuple[np.ndarray, np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray, np.ndarray]) -> float:
    """Separating-axis penetration depth of two oriented boxes (negative: the gap along the separating axis)."""
    ca, ra, ha = a
    cb, rb, hb = b
    axes = [ra[:, i] for i in range(3)] + [rb[:, i] for i in range(3)]
    for i in range(3):
        for j in range(3):
            c = np.cross(ra[:, i], rb[:, j])
            n = float(np.linalg.norm(c))
            if n > 1e-6:
                axes.append(c / n)
    d = cb - ca
    depth = math.inf
    for ax in axes:
        ra_proj = float(np.sum(ha * np.abs(ra.T @ ax)))
        rb_proj = float(np.sum(hb * np.abs(rb.T @ ax)))
        depth = min(depth, ra_proj + rb_proj - abs(float(d @ ax)))
    return depth


def body_points(body: BodySpec) -> np.ndarray:
    """World points whose convex hull bounds the body at its spec pose: a mesh's convex hull vertices, else the
    corners of its box (a compound's bounding box)."""
    if body.mesh is not None:
        from adaptpnp.assets import world_hull

        return world_hull(body.mesh, body.pose.position, body.pose.orientation)
    return box_corners(body.pose.position, body.pose.orientation, body.size)


#: Sides of the prism a cylinder is taken as when it is checked against a mesh (circumscribed: 2% wider at most).
CYLINDER_PRISM_SIDES = 16


def _polytopes(body: BodySpec) -> list[np.ndarray]:
    """The body as a union of convex pieces, each as its vertices in the world frame (for checks against meshes):
    a mesh's convex hull, a compound's parts, a cylinder's circumscribed 16-sided prism, a box's corners."""
    from adaptpnp.geometry import quat_to_matrix

    if body.mesh is not None:
        return [body_points(body)]
    centre = np.asarray(body.pose.position, dtype=float)
    rot = quat_to_matrix(body.pose.orientation)
    if body.parts is not None:
        return [centre + box_corners(pt.pose.position, pt.pose.orientation, pt.size) @ rot.T for pt in body.parts]
    if body.shape is Shape.cylinder:
        n = CYLINDER_PRISM_SIDES
        r = body.size[0] / 2 / math.cos(math.pi / n)
        ang = 2 * math.pi * np.arange(n) / n
        ring = np.stack([r * np.cos(ang), r * np.sin(ang), np.zeros(n)], axis=1)
        half = np.array([0.0, 0.0, body.size[2] / 2])
        local = np.concatenate([ring - half, ring + half])
        return [centre + local @ rot.T]
    return [body_points(body)]


def body_penetration(a: BodySpec, b: BodySpec) -> float:
    """How deep two bodies' shapes interpenetrate at their spec poses, metres (negative or ~0: apart or touching).

    Exact for boxes and compounds of boxes (the separating-axis test); cylinders are taken as octagonal prisms.
    A mesh is its convex hull (:func:`adaptpnp.assets.convex_depth`; a cylinder then a 16-sided prism).
    """
    if a.mesh is not None or b.mesh is not None:
        from adaptpnp.assets import convex_depth

        return max(convex_depth(x, y) for x in _polytopes(a) for y in _polytopes(b))
    best = -math.inf
    for pa in _convex_boxes(a):
        for pb in _convex_boxes(b):
            best = max(best, min(_box_depth(x, y) for x in pa for y in pb))
    return best


def orientation_error_deg(spec: ObjectSpec, orientation: tuple[float, ...], target: tuple[float, ...]) -> float:
    """Symmetry-aware geodesic orientation error in degrees."""
    from adaptpnp.geometry import symmetric_orientation_error

    return math.degrees(symmetric_orientation_error(orientation, target, spec.symmetries()))


def position_error_m(position: tuple[float, ...], target: tuple[float, ...]) -> float:
    """Euclidean distance between two points, metres."""
    return float(np.linalg.norm(np.asarray(position, dtype=float) - np.asarray(target, dtype=float)))
