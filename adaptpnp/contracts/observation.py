"""What a service sees of the world: images, depth, poses, camera matrices and a scene description."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from adaptpnp.contracts.common import Contract, DepthImage, EncodedImage, FiniteFloat, Pose
from adaptpnp.contracts.scene import CameraIntrinsics, CameraSpec

#: The views of an observation: ``scene`` is the main camera (``SceneSpec.camera``), ``top`` the optional second
#: one straight down (``SceneSpec.top_camera``).
ViewName = Literal["scene", "top"]


class CameraInfo(Contract):
    """The camera an observation was taken with, in both conventions people use."""

    intrinsics: CameraIntrinsics = Field(description="Pinhole intrinsics in pixels.")
    extrinsics: Pose = Field(description="Camera-to-world pose, OpenCV camera frame (x right, y down, z forward).")
    view_matrix: list[FiniteFloat] = Field(
        min_length=16, max_length=16, description="OpenGL view matrix, 16 floats column-major (pybullet's layout)."
    )
    projection_matrix: list[FiniteFloat] = Field(
        min_length=16, max_length=16, description="OpenGL projection matrix, 16 floats column-major."
    )


class ObjectDescription(Contract):
    """One body as the scene description reports it: what a perception stack would say of it."""

    name: str = Field(description="Body name.")
    role: str = Field(description="'object' for movable bodies, 'fixture' for static ones, 'table' for the support.")
    shape: str = Field(description="Collision shape.")
    size_m: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(description="Full extents along body axes, metres.")
    position: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(description="Centre in the world frame, metres.")
    yaw_deg: FiniteFloat = Field(description="Heading of the body's x axis about world z, degrees.")
    upright: bool = Field(description="Whether the body's z axis points up (within 10 degrees).")
    orientation: tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat] | None = Field(
        default=None,
        description="Full orientation (x, y, z, w) in the world frame, when known: with size_m it is the body's "
        "oriented bounding box (what a grounder needs to tell whether a camera sees past it).",
    )


class SceneDescription(Contract):
    """A short structured description of the scene, plus the same as a sentence for a VLM prompt."""

    text: str = Field(description="One paragraph describing the scene in words.")
    scene_name: str = Field(
        default="", description="Name of the scene spec, e.g. 'box-3' for seed 3 of the Box benchmark task."
    )
    bodies: list[ObjectDescription] = Field(description="Every table, fixture and object in view.")
    table_top_z: FiniteFloat = Field(description="World z of the support surface, metres.")
    table_bounds: tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        description="Table top extent (x_min, x_max, y_min, y_max), metres."
    )
    target_object: str = Field(description="The object the instruction is about.")
    target_pose: Pose | None = Field(default=None, description="The object's target pose, when the goal is a pose.")
    target_region_center: tuple[FiniteFloat, FiniteFloat, FiniteFloat] | None = Field(
        default=None, description="Centre of the target region, when the goal is a region."
    )
    gripper_max_aperture_m: FiniteFloat = Field(description="Widest opening of the gripper, metres.")


class HeldObject(Contract):
    """What the gripper holds, and how: the grasp transform the grasp recorded."""

    object: str = Field(description="Name of the held object.")
    in_hand: Pose = Field(
        description="The object's pose in the hand's frame (the tool centre point between the fingertips, z along "
        "the fingers): the object's world pose is the hand's pose times this."
    )


class ObservationView(Contract):
    """A second view of the same moment: another camera's colour image, its depth and its matrices."""

    rgb: EncodedImage = Field(description="Colour image from this view's camera.")
    depth: DepthImage | None = Field(default=None, description="Depth image aligned with the colour image.")
    camera: CameraInfo = Field(description="Camera matrices for back-projection.")


class Observation(Contract):
    """One observation of the execution environment: the main view, optionally a top-down one, and the state."""

    rgb: EncodedImage = Field(description="Colour image from the observation camera (the 'scene' view).")
    depth: DepthImage | None = Field(default=None, description="Depth image aligned with the colour image.")
    camera: CameraInfo = Field(description="Camera matrices for back-projection.")
    top: ObservationView | None = Field(
        default=None,
        description="The 'top' view: the same moment from the scene's top camera straight down, when it has one.",
    )
    object_poses: dict[str, Pose] = Field(description="Current pose of every movable object.")
    description: SceneDescription = Field(description="Structured scene description.")
    sim_time_s: FiniteFloat = Field(default=0.0, description="Simulated time since the episode started, seconds.")
    held: HeldObject | None = Field(
        default=None, description="The object in the gripper and its grasp transform; none when the hand is empty."
    )


def view_of(observation: Observation, view: ViewName = "scene") -> ObservationView:
    """The observation's image, depth and camera of one view; ``ValueError`` for a view it does not have."""
    if view == "scene":
        return ObservationView(rgb=observation.rgb, depth=observation.depth, camera=observation.camera)
    if view == "top" and observation.top is not None:
        return observation.top
    raise ValueError(f"the observation has no {view!r} view (views: {', '.join(views_of(observation))})")


def views_of(observation: Observation) -> list[ViewName]:
    """The views an observation holds, the main one first."""
    return ["scene", "top"] if observation.top is not None else ["scene"]


def camera_spec(info: CameraInfo) -> CameraSpec:
    """The scene-spec form of an observation's camera (intrinsics and extrinsics)."""
    return CameraSpec(intrinsics=info.intrinsics, extrinsics=info.extrinsics)
