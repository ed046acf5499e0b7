"""Success of a task: the target object's final pose against the scene target.

A pose target is met within the target's position and orientation tolerances (the orientation error is
symmetry-aware: ``orientation_error_deg`` of the object spec); a region target when the object's
position is inside the region.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from adaptpnp.contracts import Pose, SceneSpec, TaskResult
from adaptpnp.contracts.jobs import MovedObject
from adaptpnp.contracts.scene import orientation_error_deg, position_error_m

#: A non-target object counts as moved (a side effect in the result) beyond this distance or this angle.
MOVED_DISTANCE_M = 0.02
MOVED_ANGLE_DEG = 10.0


@dataclass
class TargetEvaluation:
    """The target object's final pose against the scene target: met or not, by how much, and why."""

    success: bool
    position_error_m: float | None = None
    orientation_error_deg: float | None = None
    in_region: bool | None = None
    message: str = ""
    moved_objects: list[MovedObject] = field(default_factory=list)

    def result(self, *, success: bool, replans: int, message: str) -> TaskResult:
        """The task result carrying this evaluation's errors."""
        return TaskResult(
            success=success,
            position_error_m=self.position_error_m,
            orientation_error_deg=self.orientation_error_deg,
            in_region=self.in_region,
            replans=replans,
            message=message,
            moved_objects=self.moved_objects,
        )


def moved_objects(scene: SceneSpec, poses: dict[str, Pose]) -> list[MovedObject]:
    """Movable objects other than the target whose pose is over 2 cm or 10 degrees from the spec's start."""
    moved = []
    for obj in scene.objects:
        pose = poses.get(obj.name)
        if obj.name == scene.target.object or pose is None:
            continue
        d = position_error_m(pose.position, obj.pose.position)
        a = orientation_error_deg(obj, pose.orientation, obj.pose.orientation)
        if d > MOVED_DISTANCE_M or a > MOVED_ANGLE_DEG:
            moved.append(MovedObject(name=obj.name, distance_m=round(d, 4), rotation_deg=round(a, 2)))
    return moved


def evaluate_target(scene: SceneSpec, poses: dict[str, Pose]) -> TargetEvaluation:
    """Whether the target object meets the scene target, with the other objects the episode moved."""
    verdict = _evaluate_target(scene, poses)
    verdict.moved_objects = moved_objects(scene, poses)
    if verdict.moved_objects:
        verdict.message += "; also moved: " + ", ".join(
            f"{m.name} ({100 * m.distance_m:.1f} cm, {m.rotation_deg:.0f} deg)" for m in verdict.moved_objects
        )
    return verdict


def _evaluate_target(scene: SceneSpec, poses: dict[str, Pose]) -> TargetEvaluation:
    """Whether the target object meets the scene target (pose within tolerances, or inside the region)."""
    target = scene.target
    pose = poses.get(target.object)
    if pose is None:
        return TargetEvaluation(False, message=f"no pose of target object {target.object!r} was observed")
    if target.region is not None:
        inside = target.region.contains(pose.position)
        where = "inside" if inside else "outside"
        return TargetEvaluation(inside, in_region=inside, message=f"{target.object} is {where} the target region")
    assert target.pose is not None
    spec = scene.object(target.object)
    pe = position_error_m(pose.position, target.pose.position)
    oe = orientation_error_deg(spec, pose.orientation, target.pose.orientation)
    tol = target.tolerances
    ok = pe <= tol.position_m and oe <= tol.orientation_deg
    message = (
        f"{target.object} is {100 * pe:.1f} cm and {oe:.1f} deg from the target "
        f"(tolerance {100 * tol.position_m:.1f} cm, {tol.orientation_deg:.1f} deg)"
    )
    return TargetEvaluation(ok, pe, oe, message=message)
