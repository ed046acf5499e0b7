"""Sub-goal pose sampling in the digital twin: generate, settle, filter, merge, rank, render.

Plain Python with typed inputs; no FastAPI, no Celery. The HTTP app and the Celery worker are thin
adapters around :func:`sample` and :func:`evaluate_chunk`.

Pipeline of one :class:`~adaptpnp.contracts.twin.SampleRequest`:

1. **Validate** the request (:func:`validate_request`): the step's primitive must have a sampler,
   its object must be a movable object, the anchor must lie above the support surface (the table
   top in issue 2; issue 4 adds fixtures as supports via a ray cast).
2. **Generate** candidate placements (:func:`generate`). Candidate ``k`` is drawn from its own
   generator seeded by ``(seed, k)``, so a candidate is the same whichever chunk evaluates it.
   ``push`` and ``moveto``: (x, y, yaw) uniform in the disc of ``position_radius_m`` around the
   anchor and ``anchor_yaw +- yaw_range_rad``, keeping the object's current resting face
   (roll/pitch) and its height above the support; candidate 0 is the anchor itself. For ``moveto``
   this is the subset of stable placements on the current face; the full 6D set (other faces,
   held-object placements) comes with issue 4. ``rotate``: tipped 90 degrees about a support edge
   onto each neighbouring face in turn, then the same (x, y, yaw) sampling on that face; a face that
   stands the object up over an adjacent low fixed stop lands where that pivot puts it instead.
   ``grasp`` and ``release`` need no sub-goal pose and fail with ``invalid_request``.
3. **Evaluate** chunks of sample ids (:func:`evaluate_chunk`): each candidate is placed in a
   per-process cached world and simulated until every movable object's linear and angular speeds
   stay under thresholds for a window, with a step cap. Infeasible candidates are rejected with
   one reason each: ``interpenetrating`` (more than 2 mm into the table, a fixture or another
   object at placement), ``fell_off`` (its centre dropped below the table top), ``unsettled``
   (never came to rest within the step cap), ``outside_workspace`` (settled with its centre outside
   the table's bounds), ``toppled`` (left its resting face: the body's up direction turned more
   than 10 degrees), ``disturbed`` (another movable object was knocked more than 1 cm or 5 degrees).
4. **Merge** the chunk results (:func:`merge`), checking every sample id was evaluated exactly once.
5. **Rank** the feasible ones (:func:`services.twin.ranking.rank`) and **render** the top ``k``
   (:func:`services.twin.prompts.render_prompts`).

Between candidates the world is reset by teleporting: every movable body is parked far apart,
one collision pass drops their contact manifolds, then all are placed again. (``restoreState``
alone keeps the manifolds: a candidate's settled pose then depended on the candidate before it by
about 6e-7 m, measured.) That erases the
solver's warm-start history, and the contact pairs are sorted (``deterministicOverlappingPairs``:
the broadphase's own order depends on what was simulated before), so a candidate's outcome is
bit-for-bit the same in a fresh world, after any other candidates, in any process running the same
pybullet build. In a scene with several movable objects the others sleep while a candidate settles
(:meth:`TwinWorld.place_all`); a candidate that wakes one is simulated again with all awake, so
sleeping changes no outcome. The stated tolerance of determinism across chunkings (and machines) is
1e-6 m and 1e-6 rad.
"""

from __future__ import annotations

import hashlib
import math
import os
import threading
import time
from collections import Counter, OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import pybullet as p
from pydantic import BaseModel, ConfigDict, Field

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.plan import Primitive
from adaptpnp.contracts.scene import ObjectSpec, SceneSpec, Shape
from adaptpnp.contracts.twin import SampleRequest, SampleResult
from adaptpnp.errors import http_status
from adaptpnp.geometry import (
    box_corners,
    matrix_to_quat,
    quat_from_axis_angle,
    quat_from_yaw,
    quat_multiply,
    quat_to_matrix,
    wrap_angle,
)
from adaptpnp.sim.world import World

# -- errors ---------------------------------------------------------------------------------------


class TwinError(Exception):
    """A sampling failure with a closed-set code, an HTTP status and a message that says what to do.

    The HTTP app maps it one to one onto :class:`services.common.http.ServiceError`.
    """

    def __init__(self, code: ErrorCode, message: str, status: int | None = None) -> None:
        super().__init__(message)
        self.code = code
        self.message = message
        self.status = status if status is not None else http_status(code)


# -- feasibility parameters -----------------------------------------------------------------------

#: Rejection reasons, in the order they are checked after settling (``interpenetrating`` before).
REJECTION_REASONS = ("interpenetrating", "fell_off", "unsettled", "outside_workspace", "toppled", "disturbed")


@dataclass(frozen=True)
class SettleParams:
    """Thresholds of settling and of the feasibility filter."""

    lin_tol: float = 0.005  #: m/s: every movable object slower than this ...
    ang_tol: float = math.radians(3.0)  #: rad/s: ... and turning slower than this ...
    window: int = 24  #: ... for this many consecutive steps (0.1 s) counts as settled
    max_steps: int = 480  #: step cap (2 s of simulated time); not settled by then: ``unsettled``
    penetration_m: float = 0.002  #: deeper overlap than this at placement: ``interpenetrating``
    topple_deg: float = 10.0  #: the body's up direction turned more than this: ``toppled``
    disturb_m: float = 0.01  #: another object moved more than this ...
    disturb_deg: float = 5.0  #: ... or turned more than this: ``disturbed``
    fall_check_every: int = 24  #: steps between checks for a candidate falling off the table
    lift_step_m: float = 0.005  #: a candidate overlapping a fixture is lifted along +z in steps of this ...
    lift_max_m: float = 0.10  #: ... up to this; still overlapping then: ``interpenetrating``
    contact_m: float = 0.002  #: a settled object this close to a fixture rests on/against it


DEFAULT_SETTLE = SettleParams()

# Parking spot of bodies during a reset: far below the table and far apart from each other.
_PARK_ORIGIN = (0.0, 0.0, -1000.0)
_PARK_SPACING_M = 50.0
#: Bullet's sleep threshold of movable bodies (sum of squared linear and angular speeds, SI): a sleeping
#: bystander that a candidate sets moving faster than 1 mm/s (or 1 mrad/s) wakes and stays awake.
_WAKE_MOTION = 1e-6
#: The threshold during the parked step of a reset: the one step a body told to sleep is still integrated
#: (falling, about 0.04 m/s) must not wake it up again.
_PARKED_SLEEP_MOTION = 1.0
#: The candidate's activation while it settles: awake, and never falling asleep.
_AWAKE = p.ACTIVATION_STATE_DISABLE_SLEEPING | p.ACTIVATION_STATE_WAKE_UP


# -- chunk results (the wire format between workers and the orchestrator) -----------------------


class Outcome(BaseModel):
    """What happened to one candidate: feasible with its settled pose, or rejected with a reason."""

    model_config = ConfigDict(extra="forbid")

    sample_id: int = Field(ge=0, description="Index of the candidate in the seeded stream.")
    reason: str | None = Field(default=None, description="Rejection reason; none when feasible.")
    pose: Pose | None = Field(default=None, description="Settled object pose, for feasible candidates.")
    steps: int = Field(default=0, ge=0, description="Physics steps simulated.")
    contacts: list[str] = Field(
        default_factory=list,
        description="Static fixtures (not the table) the settled object touches, sorted by name; empty when it "
        "rests on the table alone or was rejected.",
    )
    lift_m: float = Field(
        default=0.0, ge=0.0, description="How far the candidate was lifted along +z to clear a fixture before settling."
    )

    @property
    def feasible(self) -> bool:
        """Whether the candidate passed the feasibility filter."""
        return self.reason is None


class ChunkResult(BaseModel):
    """The outcomes of one chunk of sample ids, and who computed them."""

    model_config = ConfigDict(extra="forbid")

    outcomes: list[Outcome] = Field(description="One outcome per sample id of the chunk, in request order.")
    pid: int = Field(description="Process id that evaluated the chunk.")
    elapsed_s: float = Field(description="Wall time of the chunk, seconds.")
    task_id: str | None = Field(default=None, description="Celery task id, when a worker ran the chunk.")
    hostname: str | None = Field(default=None, description="Celery worker node name, when a worker ran the chunk.")

    @property
    def rejected(self) -> dict[str, int]:
        """Rejected candidates by reason."""
        return dict(Counter(o.reason for o in self.outcomes if o.reason is not None))


# -- request validation ---------------------------------------------------------------------------


def _table_bounds(spec: SceneSpec) -> tuple[float, float, float, float]:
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
    x0, x1, y0, y1 = _table_bounds(spec)
    out = [("table", spec.table.height)] if (x0 < x < x1 and y0 < y < y1) else []
    out.extend((f.name, f.top) for f in fixture_footprints(spec) if f.covers(x, y))
    return out


#: An anchor this far below the lowest support under it is rejected (it is not on a surface).
ANCHOR_BELOW_TOP_M = 0.02
#: An anchor this far above the highest support under it is rejected (no support surface near the point).
ANCHOR_ABOVE_TOP_M = 0.5


def validate_request(request: SampleRequest) -> ObjectSpec:
    """The object the step acts on; :class:`TwinError` (``invalid_request``) naming what is wrong otherwise."""
    spec = request.scene
    step = request.step
    if step.primitive not in GENERATORS:
        supported = ", ".join(sorted(p.value for p in GENERATORS))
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
        x0, x1, y0, y1 = _table_bounds(spec)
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


def current_poses(request: SampleRequest) -> dict[str, Pose]:
    """Pose of every movable object: the request's ``object_poses``, else the spec's pose."""
    return {o.name: request.object_poses.get(o.name, o.pose) for o in request.scene.objects}


# -- generation -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Placement:
    """A candidate pose of the step's object, before simulation."""

    sample_id: int
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]


def heading_of(q: Sequence[float]) -> float:
    """Heading (radians) of a body: its x axis projected on the world xy plane.

    When the x axis stands (nearly) vertical, the y axis's heading minus 90 degrees, so a heading
    is defined on every resting face; it is the same convention as :func:`adaptpnp.geometry.yaw_of`
    whenever the x axis is horizontal enough to have one.
    """
    m = quat_to_matrix(q)
    if math.hypot(m[0, 0], m[1, 0]) > 0.2:
        return math.atan2(m[1, 0], m[0, 0])
    return wrap_angle(math.atan2(m[1, 1], m[0, 1]) - math.pi / 2)


def with_heading(q: Sequence[float], yaw: float) -> tuple[float, float, float, float]:
    """``q`` turned about world z so its heading is ``yaw``; roll and pitch (the resting face) are kept."""
    dq = quat_from_yaw(yaw - heading_of(q))
    out = quat_multiply(dq, q)
    return (float(out[0]), float(out[1]), float(out[2]), float(out[3]))


def resting_offset(obj: ObjectSpec, orientation: Sequence[float]) -> float:
    """Height of the object's centre above its lowest point at an orientation (the same for any heading)."""
    corners = box_corners((0.0, 0.0, 0.0), orientation, obj.size)
    return float(-corners[:, 2].min())


def anchor_heading(request: SampleRequest, current: Pose) -> float:
    """The heading sampled around: ``anchor_yaw``, else the object's current heading."""
    return float(request.anchor_yaw) if request.anchor_yaw is not None else heading_of(current.orientation)


def candidate_rng(seed: int, sample_id: int) -> np.random.Generator:
    """The generator of candidate ``sample_id``: seeded by ``(seed, sample_id)`` only."""
    return np.random.default_rng(np.random.SeedSequence([seed % 2**64, sample_id]))


def generate_se2(request: SampleRequest, sample_ids: Sequence[int]) -> list[Placement]:
    """(x, y, yaw) around the anchor on the current resting face, at the current height above the support.

    Position: uniform in the disc of ``position_radius_m`` around the anchor's (x, y). Heading:
    uniform in ``anchor_yaw +- yaw_range_rad``. Candidate 0 is the anchor itself.
    """
    assert request.step.object is not None
    obj = request.scene.object(request.step.object)
    current = current_poses(request)[obj.name]
    yaw0 = anchor_heading(request, current)
    z = request.scene.table.height + resting_offset(obj, current.orientation)
    ax, ay, _ = request.anchor
    radius, yaw_range = request.position_radius_m, request.yaw_range_rad
    out = []
    for k in sample_ids:
        if k == 0:
            x, y, yaw = ax, ay, yaw0
        else:
            u = candidate_rng(request.seed, k).random(3)
            r, theta = radius * math.sqrt(u[0]), 2.0 * math.pi * u[1]
            x, y = ax + r * math.cos(theta), ay + r * math.sin(theta)
            yaw = yaw0 + yaw_range * (2.0 * u[2] - 1.0)
        out.append(Placement(int(k), (float(x), float(y), float(z)), with_heading(current.orientation, yaw)))
    return out


def edge_rotations(q: Sequence[float]) -> list[tuple[float, float, float, float]]:
    """Orientations after tipping 90 degrees about a support edge: onto each face adjacent to the one down now.

    The edges are those parallel to the body axes that lie (nearly) horizontal: turning +-90 degrees
    about each such axis's world direction puts a neighbouring face down (four for a box lying on a face).
    """
    m = quat_to_matrix(q)
    out = []
    for axis in range(3):
        if abs(m[2, axis]) < 0.5:
            direction = m[:, axis]
            for angle in (math.pi / 2, -math.pi / 2):
                turned = quat_multiply(quat_from_axis_angle(direction, angle), q)
                out.append((float(turned[0]), float(turned[1]), float(turned[2]), float(turned[3])))
    return out


def generate_rotate(request: SampleRequest, sample_ids: Sequence[int]) -> list[Placement]:
    """Tipped onto a neighbouring face about a support edge, then (x, y, yaw) around the anchor on that face.

    Candidate ``k`` uses face ``k mod F`` of the ``F`` neighbouring faces (:func:`edge_rotations`);
    candidates ``0..F-1`` stand exactly at the anchor, the heading kept (or ``anchor_yaw``); later ones
    are drawn like push candidates. A face that stands the object up (its centre rises) over a low fixed
    stop at its leading bottom edge (:func:`adaptpnp.pivot.find_stop`, the support the rotate skill
    pivots against) lands where that pivot puts it instead (:func:`stand_up_landings`).
    """
    assert request.step.object is not None
    obj = request.scene.object(request.step.object)
    current = current_poses(request)[obj.name]
    faces = edge_rotations(current.orientation)
    if not faces:
        raise TwinError(
            ErrorCode.invalid_request, f"{obj.name!r} rests on no face with a horizontal edge; it cannot be rotated"
        )
    placed = placements_on_faces(
        request,
        obj,
        faces,
        sample_ids,
        lambda face: float(request.anchor_yaw) if request.anchor_yaw is not None else heading_of(face),
        request.yaw_range_rad,
    )
    landings = stand_up_landings(request.scene, obj, current, faces)
    if not landings:
        return placed
    out = []
    for pl in placed:
        i = pl.sample_id % len(faces)
        if i not in landings:
            out.append(pl)
            continue
        x, y, base = landings[i]
        q = tuple(float(c) for c in faces[i])
        if pl.sample_id >= len(faces):  # a little scatter about the landing: 1 cm, 3 degrees
            u = candidate_rng(request.seed, pl.sample_id).random(3)
            r, theta = STAND_UP_SCATTER_M * math.sqrt(u[0]), 2.0 * math.pi * u[1]
            x, y = x + r * math.cos(theta), y + r * math.sin(theta)
            q = with_heading(q, heading_of(q) + STAND_UP_SCATTER_RAD * (2.0 * u[2] - 1.0))
        out.append(Placement(pl.sample_id, (x, y, base + resting_offset(obj, q)), q))  # type: ignore[arg-type]
    return out


#: Scatter of stand-up candidates about the pivot's landing place.
STAND_UP_SCATTER_M = 0.01
STAND_UP_SCATTER_RAD = math.radians(3.0)


def stand_up_landings(
    scene: SceneSpec, obj: ObjectSpec, current: Pose, faces: Sequence[Sequence[float]]
) -> dict[int, tuple[float, float, float]]:
    """For each face of ``faces`` that stands the object up over a stop: ``(x, y, support z)`` where it lands.

    The tipping direction of a face is where its rotation moves the top; the stop is looked for as the rotate
    skill does (a fixture at most a third of the object's current height, meeting its leading bottom edge
    within a few centimetres); the landing centre is half the current height beyond the stop's near face
    (:func:`adaptpnp.pivot.stood_up_center`), on the stop's top when the stop reaches under it.
    """
    from adaptpnp.pivot import find_stop, stood_up_center, top_at

    if obj.shape is not Shape.box or not scene.fixtures:
        return {}
    m = quat_to_matrix(current.orientation)
    up_axis = int(np.argmax(np.abs(m[2, :])))  # the body axis that points (most nearly) up now
    up_sign = float(np.sign(m[2, up_axis]))
    height_now = resting_offset(obj, current.orientation)
    out = {}
    for i, face in enumerate(faces):
        if resting_offset(obj, face) <= height_now + 1e-3:
            continue  # tipping down: no support needed
        u = quat_to_matrix(face)[:2, up_axis] * up_sign  # where the tip moves the top: the tipping direction
        if np.linalg.norm(u) < 0.5:
            continue
        stop = find_stop(scene, obj, current, u, max_height=2 * height_now / 3)
        if stop is None:
            continue
        x, y = stood_up_center(obj, current, u, stop)
        fixture = next(f for f in scene.fixtures if f.name == stop.fixture)
        top = top_at(fixture, x, y, below=scene.table.height + 2 * height_now)
        out[i] = (x, y, max(scene.table.height, top if top is not None else scene.table.height))
    return out


def placements_on_faces(
    request: SampleRequest,
    obj: ObjectSpec,
    faces: Sequence[Sequence[float]],
    sample_ids: Sequence[int],
    heading: Callable[[Sequence[float]], float],
    yaw_range: float,
) -> list[Placement]:
    """Candidate ``k`` rests on face ``k mod F`` (an orientation) on the table around the anchor.

    Candidates ``0..F-1`` stand exactly at the anchor with heading ``heading(face)``; later ones are drawn
    uniformly in the disc of ``position_radius_m`` and ``heading(face) +- yaw_range``, like push candidates.
    """
    ax, ay, _ = request.anchor
    radius = request.position_radius_m
    out = []
    for k in sample_ids:
        face = faces[k % len(faces)]
        yaw0 = heading(face)
        if k < len(faces):
            x, y, yaw = ax, ay, yaw0
        else:
            u = candidate_rng(request.seed, k).random(3)
            r, theta = radius * math.sqrt(u[0]), 2.0 * math.pi * u[1]
            x, y = ax + r * math.cos(theta), ay + r * math.sin(theta)
            yaw = yaw0 + yaw_range * (2.0 * u[2] - 1.0)
        q = with_heading(face, yaw)
        z = request.scene.table.height + resting_offset(obj, q)
        out.append(Placement(int(k), (float(x), float(y), float(z)), q))
    return out


#: Heading half-range of moveto candidates placed in a given target pose (``anchor_pose``).
TARGET_YAW_RANGE_RAD = math.radians(5.0)
#: An object tilted less than this from its nearest resting face lies on that face (moveto keeps it).
ON_FACE_DEG = 10.0


def resting_orientations(obj: ObjectSpec) -> list[tuple[float, tuple[float, float, float, float]]]:
    """Every orientation in which the object rests on one of its faces, heading 0, with its centre's height
    above the support: a box on each of its six faces; a cylinder on either end or on its side. Sorted by
    that height, lowest (most stable) first."""
    out = []
    if obj.shape is Shape.box:
        for i in range(3):
            for sign in (1.0, -1.0):
                cols = [np.zeros(3) for _ in range(3)]
                cols[i] = np.array([0.0, 0.0, -sign])
                cols[(i + 1) % 3] = np.array([1.0, 0.0, 0.0])
                cols[(i + 2) % 3] = np.cross(cols[i], cols[(i + 1) % 3])
                q = matrix_to_quat(np.column_stack(cols))
                q = with_heading(q, 0.0)
                out.append((obj.size[i] / 2, q))
    else:
        radius, height = obj.size[0] / 2, obj.size[2]
        for q in ((0.0, 0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0), quat_from_axis_angle((1.0, 0.0, 0.0), math.pi / 2)):
            q = tuple(float(c) for c in q)
            out.append((height / 2 if abs(quat_to_matrix(q)[2, 2]) > 0.5 else radius, q))  # type: ignore[arg-type]
    out.sort(key=lambda row: row[0])
    return out  # type: ignore[return-value]


def generate_moveto(request: SampleRequest, sample_ids: Sequence[int]) -> list[Placement]:
    """Stable placements of the (held) object around the anchor.

    With ``anchor_pose`` (a moveto to the task's target pose) the candidates rest in that pose's
    orientation, heading sampled as below. Else, when the object lies on a face now (tilted less than
    :data:`ON_FACE_DEG` from it), the candidates keep that face (:func:`generate_se2`). Otherwise (a card
    held tilted after a grasp off a wall or a ramp) they rest on its most stable faces (the lowest centre,
    within 1 mm: a card's two broad faces), candidate ``k`` on face ``k mod F``, heading ``anchor_yaw``
    (else the current heading) with the same (x, y, yaw) sampling; candidates ``0..F-1`` stand exactly at
    the anchor.
    """
    assert request.step.object is not None
    obj = request.scene.object(request.step.object)
    current = current_poses(request)[obj.name]
    up_now = _up_in_body(current.orientation)
    faces = resting_orientations(obj)
    if request.anchor_pose is not None:
        stable = [tuple(float(c) for c in request.anchor_pose.orientation)]
    elif min(math.degrees(_angle_between(up_now, _up_in_body(q))) for _, q in faces) <= ON_FACE_DEG:
        return generate_se2(request, sample_ids)
    else:
        lowest = faces[0][0]
        stable = [q for h, q in faces if h <= lowest + 0.001]
    yaw0 = anchor_heading(request, current)
    yaw_range = request.yaw_range_rad
    if request.anchor_pose is not None:
        yaw_range = min(yaw_range, TARGET_YAW_RANGE_RAD)  # the target's heading is known: sample close to it
    return placements_on_faces(request, obj, stable, sample_ids, lambda _face: yaw0, yaw_range)


#: Candidate generators by primitive. Issue 4 adds a full 6D ``moveto`` (other faces, held-object placements).
def generate_push(request: SampleRequest, sample_ids: Sequence[int]) -> list[Placement]:
    """Push candidates: resting on the faces of the fixture the step's place names
    (:func:`services.twin.fixtures.generate_against`), else (x, y, yaw) on the table (:func:`generate_se2`)."""
    from services.twin.fixtures import generate_against, place_fixture

    fixture = place_fixture(request)
    if fixture is not None:
        placed = generate_against(request, sample_ids, fixture)
        if placed is not None:
            return placed
    return generate_se2(request, sample_ids)


GENERATORS: dict[Primitive, Callable[[SampleRequest, Sequence[int]], list[Placement]]] = {
    Primitive.push: generate_push,
    Primitive.rotate: generate_rotate,
    Primitive.moveto: generate_moveto,
}


def generate(request: SampleRequest, sample_ids: Sequence[int]) -> list[Placement]:
    """The candidate placements of ``sample_ids`` for the request's primitive."""
    gen = GENERATORS.get(request.step.primitive)
    if gen is None:
        validate_request(request)  # raises the "not supported" error
    assert gen is not None
    return gen(request, sample_ids)


# -- worlds ---------------------------------------------------------------------------------------


def _up_in_body(q: Sequence[float]) -> np.ndarray:
    """World up expressed in the body frame (which face points down, in effect)."""
    return quat_to_matrix(q)[2, :]


def _angle_between(a: np.ndarray, b: np.ndarray) -> float:
    return math.acos(max(-1.0, min(1.0, float(np.dot(a, b)))))


def _quat_angle(a: Sequence[float], b: Sequence[float]) -> float:
    d = abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])
    return 2.0 * math.acos(min(1.0, d))


class TwinWorld:
    """A cached pybullet world of one scene (no arm), with the candidate reset and settle loop.

    Not thread-safe by itself: hold :attr:`lock` around every use.
    """

    def __init__(self, spec: SceneSpec, *, sleeping: bool = True) -> None:
        self.spec = spec
        self.world = World(spec)
        self.lock = threading.Lock()
        self.object_ids = {name: self.world.body_id(name) for name in self.world.object_names}
        #: Bystanders (movable objects other than the candidate) sleep until something touches them; only
        #: worth it, and only used, with more than one movable object. See :meth:`place_all`.
        self.sleeping = sleeping and len(self.object_ids) > 1
        if self.sleeping:
            for bid in self.object_ids.values():
                p.changeDynamics(bid, -1, sleepThreshold=_WAKE_MOTION, physicsClientId=self.client)
        # Contact pairs sorted, not in the broadphase's history-dependent order: without it the solver met
        # the contacts in an order that depended on the candidates simulated before, and 66 of 300 dropped
        # clutter candidates settled differently in reverse order (measured); with it, bit for bit the same.
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=self.client)
        others = ["table", *(f.name for f in spec.fixtures)]
        self.static_ids = [self.world.body_id(n) for n in others]
        self.table_id = self.world.body_id("table")
        self.fixture_ids = {f.name: self.world.body_id(f.name) for f in spec.fixtures}
        self.footprints = {f.name: f for f in fixture_footprints(spec)}
        self.bounds = _table_bounds(spec)
        self.top = spec.table.height
        #: The lowest top of any support: below it an object has fallen off everything.
        self.lowest_top = min([self.top, *(f.top for f in self.footprints.values())])

    @property
    def client(self) -> int:
        """The pybullet client id (-1 once closed)."""
        return self.world.client

    def close(self) -> None:
        """Disconnect the pybullet client."""
        self.world.close()

    def place_all(
        self,
        poses: dict[str, tuple[Sequence[float], Sequence[float]]],
        active: str | None = None,
        *,
        asleep: bool = True,
    ) -> None:
        """Reset every movable object to a pose with zero velocity and no contact history.

        Parks all movable bodies far apart, runs one collision pass so Bullet drops their contact
        manifolds (and with them the solver's warm-start), then places them.

        With :attr:`sleeping` and ``asleep``, every object but ``active`` (the candidate) is put to
        sleep: Bullet integrates no sleeping body until an awake one touches it, so untouched bystanders
        cost nothing. Teleporting does not change a body's sleep state (a sleeping body set in mid-air
        stays there, measured): the candidate is woken explicitly and may never fall asleep itself. A
        body told to sleep while awake is integrated once more, so the reset runs two steps of the parked
        bodies (with a sleep threshold the falling bodies stay under) to have every bystander asleep
        whatever the candidate before it did to it. :meth:`evaluate` redoes a candidate that woke a
        bystander with ``asleep=False``: all awake, as without sleeping.
        """
        cid = self.client
        for i, bid in enumerate(self.object_ids.values()):
            park = (_PARK_ORIGIN[0] + _PARK_SPACING_M * i, _PARK_ORIGIN[1], _PARK_ORIGIN[2])
            p.resetBasePositionAndOrientation(bid, park, (0.0, 0.0, 0.0, 1.0), physicsClientId=cid)
        sleep = self.sleeping and asleep and active is not None
        if sleep:
            for name, bid in self.object_ids.items():
                if name == active:
                    p.changeDynamics(bid, -1, activationState=_AWAKE, physicsClientId=cid)
                else:
                    state = p.ACTIVATION_STATE_ENABLE_SLEEPING | p.ACTIVATION_STATE_WAKE_UP
                    p.changeDynamics(bid, -1, activationState=state, physicsClientId=cid)
                    p.changeDynamics(
                        bid,
                        -1,
                        activationState=p.ACTIVATION_STATE_SLEEP,
                        sleepThreshold=_PARKED_SLEEP_MOTION,
                        physicsClientId=cid,
                    )
            for _ in range(2):
                p.stepSimulation(physicsClientId=cid)
            for name, bid in self.object_ids.items():
                if name != active:
                    p.changeDynamics(bid, -1, sleepThreshold=_WAKE_MOTION, physicsClientId=cid)
        elif self.sleeping:  # every body awake again, and stepped once so Bullet sees it awake
            for bid in self.object_ids.values():
                p.changeDynamics(bid, -1, activationState=_AWAKE, physicsClientId=cid)
            p.stepSimulation(physicsClientId=cid)
        if not sleep:
            p.performCollisionDetection(physicsClientId=cid)
        for name, bid in self.object_ids.items():
            pos, orn = poses[name]
            p.resetBasePositionAndOrientation(bid, pos, orn, physicsClientId=cid)
            p.resetBaseVelocity(bid, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), physicsClientId=cid)
            if not sleep or name == active:
                p.changeDynamics(bid, -1, activationState=p.ACTIVATION_STATE_WAKE_UP, physicsClientId=cid)

    def penetration(self, name: str) -> float:
        """Deepest overlap (metres, positive) of a movable object with anything else, at the current poses."""
        return max(self.penetrations(name))

    def penetrations(self, name: str) -> tuple[float, float]:
        """Deepest overlap (metres, positive) of a movable object with (the table or another movable object,
        a fixture), at the current poses."""
        cid = self.client
        bid = self.object_ids[name]
        hard, fixture = 0.0, 0.0
        fixture_ids = set(self.fixture_ids.values())
        others = self.static_ids + [b for n, b in self.object_ids.items() if n != name]
        for other in others:
            for pt in p.getClosestPoints(bid, other, distance=0.0, physicsClientId=cid):
                depth = -float(pt[8])
                if other in fixture_ids:
                    fixture = max(fixture, depth)
                else:
                    hard = max(hard, depth)
        return hard, fixture

    def lift_clear(self, name: str, placement: Placement, params: SettleParams) -> float | None:
        """Lift an object that overlaps a fixture along +z in steps until clear of everything.

        Returns the lift (0 when it was clear where placed), or ``None`` when it overlaps the table or
        another movable object, or is still in a fixture after ``lift_max_m``.
        """
        cid = self.client
        bid = self.object_ids[name]
        x, y, z = placement.position
        n_steps = round(params.lift_max_m / params.lift_step_m)
        for i in range(n_steps + 1):
            lift = i * params.lift_step_m
            if i:
                p.resetBasePositionAndOrientation(bid, (x, y, z + lift), placement.orientation, physicsClientId=cid)
            hard, fixture = self.penetrations(name)
            if hard > params.penetration_m:
                return None
            if fixture <= params.penetration_m:
                return lift
        return None

    def fixture_contacts(self, name: str, params: SettleParams) -> list[str]:
        """Fixtures (not the table) within ``contact_m`` of a movable object, sorted by name."""
        cid = self.client
        bid = self.object_ids[name]
        return sorted(
            fname
            for fname, fid in self.fixture_ids.items()
            if p.getClosestPoints(bid, fid, distance=params.contact_m, physicsClientId=cid)
        )

    def touches_table(self, name: str, params: SettleParams) -> bool:
        """Whether a movable object is within ``contact_m`` of the table."""
        return bool(
            p.getClosestPoints(
                self.object_ids[name], self.table_id, distance=params.contact_m, physicsClientId=self.client
            )
        )

    def evaluate(
        self,
        name: str,
        placement: Placement,
        current: dict[str, Pose],
        params: SettleParams = DEFAULT_SETTLE,
    ) -> Outcome:
        """Place one candidate among the other objects at their current poses, settle and classify it.

        With :attr:`sleeping`, the bystanders sleep; a candidate that set one moving is simulated again
        with all awake, so the outcome is the one without sleeping (sleeping saves time, and changes no
        result: tests/twin/test_twin_correctness.py compares resting candidates, which leave the bystanders
        asleep, and boxes dropped among the blocks, which wake them; Bullet also wakes bystanders a few
        centimetres from a falling candidate that it never touches, measured, and those are redone too).
        """
        poses = {n: pose.as_tuple() for n, pose in current.items()}
        poses[name] = (placement.position, placement.orientation)
        if self.sleeping:
            outcome, woke = self._evaluate(name, placement, poses, params, asleep=True)
            if not woke:
                return outcome
        return self._evaluate(name, placement, poses, params, asleep=False)[0]

    def _evaluate(
        self,
        name: str,
        placement: Placement,
        poses: dict[str, tuple[Sequence[float], Sequence[float]]],
        params: SettleParams,
        *,
        asleep: bool,
    ) -> tuple[Outcome, bool]:
        """One simulation of a candidate: its outcome, and whether a sleeping bystander was woken (moved)."""
        cid = self.client
        self.place_all(poses, active=name, asleep=asleep)
        sid = placement.sample_id
        lift = self.lift_clear(name, placement, params)
        if lift is None:
            return Outcome(sample_id=sid, reason="interpenetrating"), False
        bystanders = [b for n, b in self.object_ids.items() if n != name]
        sleep = asleep and self.sleeping
        placed = [p.getBasePositionAndOrientation(b, physicsClientId=cid) for b in bystanders] if sleep else []

        bid = self.object_ids[name]
        # the candidate moves most: test it first; sleeping bystanders do not move (one that woke up and
        # did, had the candidate simulated again with all awake, below)
        ids = [bid] if sleep else [bid, *bystanders]
        lin2, ang2 = params.lin_tol**2, params.ang_tol**2
        fall_z = self.lowest_top - 0.05
        calm, steps, settled, fell = 0, 0, False, False
        while steps < params.max_steps:
            p.stepSimulation(physicsClientId=cid)
            steps += 1
            still = True
            for b in ids:
                lin, ang = p.getBaseVelocity(b, physicsClientId=cid)
                if (
                    lin[0] * lin[0] + lin[1] * lin[1] + lin[2] * lin[2] >= lin2
                    or ang[0] * ang[0] + ang[1] * ang[1] + ang[2] * ang[2] >= ang2
                ):
                    still = False
                    break
            if still:
                calm += 1
                if calm >= params.window:
                    settled = True
                    break
            else:
                calm = 0
                if steps % params.fall_check_every == 0:
                    z = p.getBasePositionAndOrientation(bid, physicsClientId=cid)[0][2]
                    if z < fall_z:
                        fell = True
                        break
        # a sleeping bystander is not integrated: it moved, by any amount, only if the candidate woke it
        if placed and any(
            p.getBasePositionAndOrientation(b, physicsClientId=cid) != q
            for b, q in zip(bystanders, placed, strict=True)
        ):
            return Outcome(sample_id=sid, reason="unsettled"), True
        pos, orn = p.getBasePositionAndOrientation(bid, physicsClientId=cid)
        x0, x1, y0, y1 = self.bounds
        contacts = self.fixture_contacts(name, params)
        below_table = pos[2] < self.top
        if fell or pos[2] < self.lowest_top or (below_table and not contacts):
            return Outcome(sample_id=sid, reason="fell_off", steps=steps, lift_m=lift), False
        if not settled:
            return Outcome(sample_id=sid, reason="unsettled", steps=steps, lift_m=lift), False
        on_table = x0 <= pos[0] <= x1 and y0 <= pos[1] <= y1
        over_fixture = any(self.footprints[f].covers(pos[0], pos[1], params.contact_m) for f in contacts)
        if not (on_table or over_fixture):
            return Outcome(sample_id=sid, reason="outside_workspace", steps=steps, lift_m=lift), False
        tilt = _angle_between(_up_in_body(orn), _up_in_body(placement.orientation))
        if math.degrees(tilt) > params.topple_deg and not contacts:
            return Outcome(sample_id=sid, reason="toppled", steps=steps, lift_m=lift), False
        for other, other_bid in self.object_ids.items():
            if other == name:
                continue
            opos, oorn = p.getBasePositionAndOrientation(other_bid, physicsClientId=cid)
            ref_pos, ref_orn = poses[other]
            moved = math.dist(opos, ref_pos)
            turned = math.degrees(_quat_angle(oorn, ref_orn))
            if moved > params.disturb_m or turned > params.disturb_deg:
                return Outcome(sample_id=sid, reason="disturbed", steps=steps, lift_m=lift), False
        outcome = Outcome(
            sample_id=sid, pose=Pose(position=pos, orientation=orn), steps=steps, contacts=contacts, lift_m=lift
        )
        return outcome, False


def scene_key(spec: SceneSpec) -> str:
    """Cache key of a scene: a hash of its canonical JSON."""
    return hashlib.sha256(spec.model_dump_json().encode()).hexdigest()


class WorldCache:
    """Per-process LRU of :class:`TwinWorld` keyed by the scene spec's hash; evicted worlds are closed."""

    def __init__(self, maxsize: int = 4) -> None:
        self.maxsize = maxsize
        self._worlds: OrderedDict[str, TwinWorld] = OrderedDict()
        self._lock = threading.Lock()
        self._pid = os.getpid()
        self.builds = 0

    def get(self, spec: SceneSpec) -> TwinWorld:
        """The world of ``spec``, built on first use."""
        key = scene_key(spec)
        with self._lock:
            if self._pid != os.getpid():  # inherited through fork: pybullet clients do not survive it
                self._worlds.clear()
                self._pid = os.getpid()
            world = self._worlds.get(key)
            if world is not None:
                self._worlds.move_to_end(key)
                return world
            world = TwinWorld(spec)
            self.builds += 1
            self._worlds[key] = world
            while len(self._worlds) > self.maxsize:
                _, old = self._worlds.popitem(last=False)
                with old.lock:
                    old.close()
            return world

    def clear(self) -> None:
        """Close every cached world."""
        with self._lock:
            for world in self._worlds.values():
                with world.lock:
                    world.close()
            self._worlds.clear()

    def __len__(self) -> int:
        return len(self._worlds)


#: The process's world cache (each Celery worker process and the HTTP process has its own).
WORLDS = WorldCache()


# -- chunk evaluation -----------------------------------------------------------------------------


def evaluate_chunk(
    request: SampleRequest,
    sample_ids: Sequence[int],
    *,
    cache: WorldCache | None = None,
    params: SettleParams = DEFAULT_SETTLE,
) -> ChunkResult:
    """Simulate the candidates ``sample_ids`` of a request and classify each (the unit of work of a worker)."""
    t0 = time.perf_counter()
    obj = validate_request(request)
    placements = generate(request, sample_ids)
    current = current_poses(request)
    world = (cache or WORLDS).get(request.scene)
    with world.lock:
        outcomes = [world.evaluate(obj.name, pl, current, params) for pl in placements]
    return ChunkResult(outcomes=outcomes, pid=os.getpid(), elapsed_s=time.perf_counter() - t0)


# -- runners, merging, orchestration --------------------------------------------------------------


class Runner(Protocol):
    """Runs chunks of a request somewhere and returns one :class:`ChunkResult` per chunk, in order."""

    def run(self, request: SampleRequest, chunks: list[list[int]]) -> list[ChunkResult]:
        """Evaluate every chunk."""
        ...


class InlineRunner:
    """Evaluates the chunks one after the other in this process (the embedded default).

    Each result goes through the same JSON round trip as a Celery result, so both runners hand
    :func:`merge` identical data.
    """

    def __init__(self, cache: WorldCache | None = None) -> None:
        self.cache = cache

    def run(self, request: SampleRequest, chunks: list[list[int]]) -> list[ChunkResult]:
        """Evaluate every chunk in process."""
        out = []
        for ids in chunks:
            result = evaluate_chunk(request, ids, cache=self.cache)
            out.append(ChunkResult.model_validate_json(result.model_dump_json()))
        return out


def make_chunks(n: int, size: int) -> list[list[int]]:
    """Sample ids ``0..n-1`` cut into consecutive chunks of at most ``size``."""
    return [list(range(i, min(i + size, n))) for i in range(0, n, size)]


@dataclass
class Evaluation:
    """Merged outcomes of a whole request, one per sample id, in id order."""

    outcomes: list[Outcome]
    chunks: list[ChunkResult] = field(default_factory=list)

    @property
    def feasible(self) -> list[Outcome]:
        """Feasible outcomes, in id order."""
        return [o for o in self.outcomes if o.feasible]

    @property
    def rejected(self) -> dict[str, int]:
        """Rejected candidates by reason, in the order the filter checks them."""
        counts = Counter(o.reason for o in self.outcomes if o.reason is not None)
        return {r: counts[r] for r in (*REJECTION_REASONS, *sorted(counts)) if counts.get(r)}


def merge(request: SampleRequest, results: Sequence[ChunkResult]) -> Evaluation:
    """Merge chunk results, checking that every sample id was evaluated exactly once."""
    seen: dict[int, Outcome] = {}
    dupes: set[int] = set()
    for result in results:
        for o in result.outcomes:
            if o.sample_id in seen:
                dupes.add(o.sample_id)
            seen[o.sample_id] = o
    expected = set(range(request.n_candidates))
    missing = sorted(expected - set(seen))
    extra = sorted(set(seen) - expected)
    if dupes or missing or extra:
        raise TwinError(
            ErrorCode.internal_error,
            f"chunk results do not cover the {request.n_candidates} sample ids exactly once "
            f"(duplicated: {sorted(dupes)[:10]}, missing: {missing[:10]}, unexpected: {extra[:10]})",
        )
    return Evaluation(outcomes=[seen[k] for k in range(request.n_candidates)], chunks=list(results))


def evaluate_all(request: SampleRequest, runner: Runner | None = None) -> Evaluation:
    """Validate, chunk, run and merge: every candidate of a request evaluated once."""
    validate_request(request)
    chunks = make_chunks(request.n_candidates, request.chunk_size)
    results = (runner or InlineRunner()).run(request, chunks)
    if len(results) != len(chunks):
        raise TwinError(
            ErrorCode.internal_error, f"the runner returned {len(results)} chunk results for {len(chunks)} chunks"
        )
    return merge(request, results)


def no_feasible_message(request: SampleRequest, evaluation: Evaluation) -> str:
    """Why no candidate survived, with the rejection counts and what to try."""
    ax, ay, az = request.anchor
    counts = ", ".join(f"{reason}: {n}" for reason, n in evaluation.rejected.items())
    return (
        f"none of the {request.n_candidates} {request.step.primitive.value} candidates for "
        f"{request.step.object!r} around ({ax:.3f}, {ay:.3f}, {az:.3f}) is feasible (rejected {counts}); "
        "choose another anchor, widen position_radius_m or yaw_range_rad, or sample more candidates"
    )


def sample(request: SampleRequest, runner: Runner | None = None, *, cache: WorldCache | None = None) -> SampleResult:
    """Sub-goal candidates of one plan step: feasible, settled, ranked, the top ``k`` rendered.

    Raises :class:`TwinError`: ``invalid_request`` for a bad request, ``no_feasible_subgoal`` when
    every candidate was rejected (the message carries the counts), ``timeout`` /
    ``service_unavailable`` / ``internal_error`` from the runner.
    """
    t0 = time.perf_counter()
    evaluation = evaluate_all(request, runner)
    return finish(request, evaluation, cache=cache, started=t0)


def finish(
    request: SampleRequest,
    evaluation: Evaluation,
    *,
    cache: WorldCache | None = None,
    started: float | None = None,
) -> SampleResult:
    """Rank the merged outcomes of a request, render the top ``k`` and build the result.

    ``started`` is the ``time.perf_counter()`` at which the job began (for ``elapsed_s``).
    """
    from services.twin.prompts import render_prompts
    from services.twin.ranking import rank, select_top

    t0 = started if started is not None else time.perf_counter()
    feasible = evaluation.feasible
    if not feasible:
        raise TwinError(ErrorCode.no_feasible_subgoal, no_feasible_message(request, evaluation))
    top = select_top(request, rank(request, feasible, cache=cache), request.top_k)
    candidates = [c.to_contract(i) for i, c in enumerate(top)]
    if request.render:
        images = render_prompts(request, candidates, cache=cache)
        candidates = [c.model_copy(update={"image": img}) for c, img in zip(candidates, images, strict=True)]
    return SampleResult(
        candidates=candidates,
        n_sampled=len(evaluation.outcomes),
        n_feasible=len(feasible),
        rejected=evaluation.rejected,
        elapsed_s=time.perf_counter() - t0,
        chunks=len(evaluation.chunks),
    )
