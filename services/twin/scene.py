"""The request's scene as the twin reads it: the table's bounds, the fixtures' footprints, the support surfaces
under a point, and every movable object's current pose."""

from __future__ import annotations

from dataclasses import dataclass

from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import SceneSpec
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import box_corners


def table_bounds(spec: SceneSpec) -> tuple[float, float, float, float]:
    t = spec.table
    return (
        t.center[0] - t.size[0] / 2,
        t.center[0] + t.size[0] / 2,
        t.center[1] - t.size[1] / 2,
        t.center[1] + t.size[1] / 2,
    )


@dataclass(frozen=True)
class Footprint:
    """The world-axis-aligned footprint (x, y bounds) and top height of a static fixture."""

    name: str
    x0: float
    x1: float
    y0: float
    y1: float
    top: float

    def covers(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether the point lies over the footprint (grown by ``margin``)."""
        return self.x0 - margin < x < self.x1 + margin and self.y0 - margin < y < self.y1 + margin


def fixture_footprints(spec: SceneSpec) -> list[Footprint]:
    """Footprints of the scene's fixtures: the bounds of their oriented bounding boxes' corners."""
    out = []
    for f in spec.fixtures:
        c = box_corners(f.pose.position, f.pose.orientation, f.size)
        out.append(
            Footprint(
                f.name,
                float(c[:, 0].min()),
                float(c[:, 0].max()),
                float(c[:, 1].min()),
                float(c[:, 1].max()),
                float(c[:, 2].max()),
            )
        )
    return out


def supports_under(spec: SceneSpec, x: float, y: float) -> list[tuple[str, float]]:
    """``(name, top z)`` of every support surface above whose footprint ``(x, y)`` lies: the table, fixtures."""
    x0, x1, y0, y1 = table_bounds(spec)
    out = [("table", spec.table.height)] if (x0 < x < x1 and y0 < y < y1) else []
    out.extend((f.name, f.top) for f in fixture_footprints(spec) if f.covers(x, y))
    return out


def current_poses(request: SampleRequest) -> dict[str, Pose]:
    """Pose of every movable object: the request's ``object_poses``, else the spec's pose."""
    return {o.name: request.object_poses.get(o.name, o.pose) for o in request.scene.objects}
