"""Validation of a sample request before any candidate is generated: the step's primitive must need a sub-goal
pose, its object must be a movable object of the scene, and the anchor must lie on a support surface (the table top
or a fixture's top) under it."""

from __future__ import annotations

from adaptpnp.contracts.common import ErrorCode
from adaptpnp.contracts.plan import NEEDS_SUBGOAL
from adaptpnp.contracts.scene import ObjectSpec
from adaptpnp.contracts.twin import SampleRequest
from services.twin.scene import fixture_footprints, supports_under, table_bounds
from services.twin.types import TwinError

#: An anchor this far below the lowest support under it is rejected (it is not on a surface).
ANCHOR_BELOW_TOP_M = 0.02
#: An anchor this far above the highest support under it is rejected (no support surface near the point).
ANCHOR_ABOVE_TOP_M = 0.5


def validate_request(request: SampleRequest) -> ObjectSpec:
    """The object the step acts on; :class:`TwinError` (``invalid_request``) naming what is wrong otherwise."""
    spec = request.scene
    step = request.step
    if step.primitive not in NEEDS_SUBGOAL:
        supported = ", ".join(sorted(p.value for p in NEEDS_SUBGOAL))
        raise TwinError(
            ErrorCode.invalid_request,
            f"the twin samples no sub-goals for primitive {step.primitive.value!r} (it samples: {supported}); "
            "grasp and release act where the object is and need no sub-goal pose",
        )
    names = [o.name for o in spec.objects]
    if step.object is None:
        raise TwinError(
            ErrorCode.invalid_request, f"step {step.label()} names no object; give one of: {', '.join(names)}"
        )
    if step.object not in names:
        raise TwinError(
            ErrorCode.invalid_request,
            f"step {step.label()} acts on unknown object {step.object!r}; the scene's movable objects are "
            f"{', '.join(names)}",
        )
    unknown = sorted(set(request.object_poses) - set(names))
    if unknown:
        raise TwinError(
            ErrorCode.invalid_request,
            f"object_poses names {', '.join(map(repr, unknown))}, which are not movable objects of the scene "
            f"({', '.join(names)})",
        )
    ax, ay, az = request.anchor
    supports = supports_under(spec, ax, ay)
    if not supports:
        x0, x1, y0, y1 = table_bounds(spec)
        fixtures = "".join(
            f"; fixture {f.name!r} spans x {f.x0:.3f} to {f.x1:.3f} m and y {f.y0:.3f} to {f.y1:.3f} m"
            for f in fixture_footprints(spec)
        )
        raise TwinError(
            ErrorCode.invalid_request,
            f"anchor ({ax:.3f}, {ay:.3f}) is not above the support surface: the table top spans x {x0:.3f} to "
            f"{x1:.3f} m and y {y0:.3f} to {y1:.3f} m{fixtures}; ground the anchor on the table or a fixture",
        )
    low_name, lowest = min(supports, key=lambda s: s[1])
    high_name, highest = max(supports, key=lambda s: s[1])

    def surface(name: str) -> str:
        return "table top" if name == "table" else f"top of fixture {name!r}"

    if az < lowest - ANCHOR_BELOW_TOP_M:
        raise TwinError(
            ErrorCode.invalid_request,
            f"anchor z={az:.3f} m is {1000 * (lowest - az):.0f} mm below the {surface(low_name)} "
            f"(z={lowest:.3f} m); the anchor must lie on a surface",
        )
    if az > highest + ANCHOR_ABOVE_TOP_M:
        raise TwinError(
            ErrorCode.invalid_request,
            f"anchor z={az:.3f} m is {az - highest:.2f} m above the {surface(high_name)} (z={highest:.3f} m): "
            "no support surface near the point",
        )
    return spec.object(step.object)
