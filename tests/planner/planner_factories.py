"""Hand-built planner requests: a tiny real PNG, a box scene described as the executor would, benchmark card scenes."""

from __future__ import annotations

import base64
import io
import math

from PIL import Image

from adaptpnp.contracts import (
    AttemptRecord,
    CameraInfo,
    CameraIntrinsics,
    EncodedImage,
    ErrorCode,
    ErrorInfo,
    ObjectDescription,
    Observation,
    PlanRequest,
    PlanSkeleton,
    Pose,
    Reflection,
    SceneDescription,
)
from adaptpnp.geometry import quat_from_yaw

BOX_SIZE = (0.12, 0.16, 0.06)
APERTURE = 0.08
TARGET_POSITION = (0.62, -0.12, 0.03)
TARGET_YAW = math.radians(30.0)


def png_image(color: tuple[int, int, int] = (200, 40, 40), size: tuple[int, int] = (8, 6)) -> EncodedImage:
    """A real PNG of one colour, base64-encoded."""
    buf = io.BytesIO()
    Image.new("RGB", size, color).save(buf, format="PNG")
    return EncodedImage(width=size[0], height=size[1], data=base64.b64encode(buf.getvalue()).decode("ascii"))


def box_description(
    *, target_z: float = TARGET_POSITION[2], region: bool = False, hook: bool = False
) -> SceneDescription:
    """A 0.12 x 0.16 x 0.06 m box on a table, a pose target on the table, a gripper opening 0.08 m."""
    bodies = [
        ObjectDescription(
            name="table",
            role="table",
            shape="box",
            size_m=(1.0, 1.2, 0.05),
            position=(0.5, 0.0, -0.025),
            yaw_deg=0.0,
            upright=True,
        ),
        ObjectDescription(
            name="box",
            role="object",
            shape="box",
            size_m=BOX_SIZE,
            position=(0.45, 0.10, 0.03),
            yaw_deg=0.0,
            upright=True,
        ),
    ]
    if hook:
        bodies.append(
            ObjectDescription(
                name="hook",
                role="object",
                shape="box",
                size_m=(0.30, 0.03, 0.03),
                position=(0.35, -0.2, 0.015),
                yaw_deg=90.0,
                upright=True,
            )
        )
    target = Pose(position=(TARGET_POSITION[0], TARGET_POSITION[1], target_z), orientation=quat_from_yaw(TARGET_YAW))
    return SceneDescription(
        text="A table top at z=0.000 m spans x 0.00 to 1.00 m and y -0.60 to 0.60 m. Movable object 'box': a box of "
        "0.120 x 0.160 x 0.060 m at (0.450, 0.100, 0.030), heading 0 deg. The gripper opens at most 8 cm.",
        bodies=bodies,
        table_top_z=0.0,
        table_bounds=(0.0, 1.0, -0.6, 0.6),
        target_object="box",
        target_pose=None if region else target,
        target_region_center=(0.62, -0.12, 0.05) if region else None,
        gripper_max_aperture_m=APERTURE,
    )


def observation(description: SceneDescription | None = None) -> Observation:
    d = description or box_description()
    return Observation(
        rgb=png_image(),
        camera=CameraInfo(
            intrinsics=CameraIntrinsics(),
            extrinsics=Pose(position=(0.5, 0.0, 1.0), orientation=(1.0, 0.0, 0.0, 0.0)),
            view_matrix=[1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0],
            projection_matrix=[1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0],
        ),
        object_poses={b.name: Pose(position=b.position) for b in d.bodies if b.role == "object"},
        description=d,
    )


def failed(plan: PlanSkeleton, step: int, code: ErrorCode, attempt: int = 0, message: str = "") -> AttemptRecord:
    return AttemptRecord(
        attempt=attempt,
        plan=plan,
        failed_step=step,
        error=ErrorInfo(code=code, message=message or f"{code.value} reported by the skill"),
        reflection=Reflection(cause="see error", advice="try something else"),
    )


def plan_request(
    history: list[AttemptRecord] | None = None, description: SceneDescription | None = None
) -> PlanRequest:
    return PlanRequest(
        instruction="Move the box to the target pose.", observation=observation(description), history=history or []
    )


def card_task(task: str, seed: int = 3):  # type: ignore[no-untyped-def]
    """The scene description of a benchmark card task at reset, as the executor describes it, without its name."""
    from types import SimpleNamespace

    from adaptpnp.benchmarks import REGISTRY
    from adaptpnp.sim.render import describe

    spec = REGISTRY[task].make_scene(seed)
    poses = {b.name: b.pose for b in [*spec.objects, *spec.fixtures]}
    d = describe(SimpleNamespace(spec=spec, get_pose=poses.__getitem__))  # type: ignore[arg-type]
    return d.model_copy(update={"scene_name": ""})  # the planner must not need the task's name
