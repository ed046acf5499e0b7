"""Success of a task: the target object's final pose against the scene target.

A pose target is met within the target's position and orientation tolerances (the orientation error is
symmetry-aware: ``orientation_error_deg`` of the object spec); a region target when the object's
position is inside the region.
"""

from __future__ import annotations

from dataclasses import dataclass

from adaptpnp.contracts import Pose, SceneSpec, TaskResult
from adaptpnp.contracts.scene import orientation_error_deg, position_error_m


@dataclass
class TargetEvaluation:
    """The target object's final pose against the scene target: met or not, by how much, and why."""

    success: bool
    position_error_m: float | None = None
    orientation_error_deg: float | None = None
    in_region: bool | None = None
    message: str = ""

    def result(self, *, success: bool, replans: int, message: str) -> TaskResult:
        """The task result carrying this evaluation's errors."""
        return TaskResult(
            success=success,
            position_error_m=self.position_error_m,
            orientation_error_deg=self.orientation_error_deg,
            in_region=self.in_region,
            replans=replans,
            message=message,
        )


def evaluate_target(scene: SceneSpec, poses: dict[str, Pose]) -> TargetEvaluation:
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
