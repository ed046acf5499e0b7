"""Task families: procedurally varied versions of the eight benchmark tasks, one seed per variant.

A variant starts from the task's own scene for the same seed (so the task's resting-state mix is kept) and
changes it within the ranges in :data:`RANGES`, drawn uniformly from ``numpy.random.default_rng([seed,
0xFA11, task index])``:

- the target object's size, each axis scaled independently (so its proportions change too);
- the mass and friction of every movable object;
- the whole arrangement (objects, fixtures, target) moved on the table and turned about its centre
  (fixture position and yaw; the objects keep their place relative to the fixtures they rest in or against),
  except that fixtures belonging to the table's edge (with ``FamilyRanges.edge_fixtures``, those whose centre
  lies past it: the Slot's floor and backstop) move only along world y and do not turn;
- the target moved on its own, for tasks whose target is free on the table (box; the tool tasks' regions);
- the fixtures turned on their own about the target object (:func:`turn_fixtures`), for the Wall (its wall and
  chamfer up to 60 degrees: the card keeps its distance to the face, the face points another way);
- mirrored across the arm's x-z plane (world y -> -y) with probability 1/2.

A draw whose scene does not validate (bodies overlapping, an object off the table) is drawn again, up to
:data:`MAX_DRAWS` times. The variant is returned as a custom scene spec named ``<task>_variant-<seed>``, the
form a user would submit; ``adaptpnp bench --family TASK --variants N`` runs N of them through the API.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import ValidationError

from adaptpnp.benchmarks import REGISTRY, TASK_MODULES, get
from adaptpnp.benchmarks.common import default_cameras
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import SceneSpec, TableSpec
from adaptpnp.geometry import quat_from_yaw, quat_multiply, quat_to_matrix, rotate

#: Redraws allowed before a family gives up on a seed (an error: the ranges are wrong for that task).
MAX_DRAWS = 32


@dataclass(frozen=True)
class FamilyRanges:
    """The documented ranges of one task family (all uniform)."""

    size_scale: tuple[float, float, float, float, float, float]  # (lo, hi) per body axis x, y, z of the target
    mass_scale: tuple[float, float] = (0.7, 1.4)
    friction_scale: tuple[float, float] = (0.85, 1.15)
    shift_m: float = 0.04  # arrangement moved up to this far along world x and y
    yaw_deg: float = 12.0  # arrangement turned up to this much about its centre
    target_shift_m: float = 0.0  # free targets moved up to this far along world x and y on their own
    mirror: bool = True
    edge_fixtures: bool = False  # fixtures past the table's x edge (a slot) move only along it (world y)
    fixture_yaw_deg: float = 0.0  # the fixtures (not the target's pad) turned up to this much about the object


#: Per task: the ranges of its family. Boxes keep every horizontal extent above the 8 cm gripper aperture;
#: the Edge card's thickness spans 1.0-1.6 cm (the paper's 1 cm included). The Slot's fixtures stay at the
#: table's far edge (x): only the card, the target and the slot's place along the edge vary.
RANGES: dict[str, FamilyRanges] = {
    "box": FamilyRanges(size_scale=(0.9, 1.12, 0.9, 1.1, 0.92, 1.1), target_shift_m=0.03),
    "book": FamilyRanges(size_scale=(0.95, 1.05, 1.0, 1.0, 0.95, 1.05), shift_m=0.03, yaw_deg=8.0),
    "edge": FamilyRanges(size_scale=(0.9, 1.1, 0.9, 1.1, 0.66, 1.05)),
    "wall": FamilyRanges(size_scale=(0.9, 1.1, 0.9, 1.1, 0.95, 1.15), fixture_yaw_deg=60.0),
    "slope": FamilyRanges(size_scale=(0.9, 1.1, 0.9, 1.1, 0.95, 1.15)),
    "slot": FamilyRanges(size_scale=(0.95, 1.05, 0.95, 1.05, 0.95, 1.1), edge_fixtures=True),
    "tool_hook": FamilyRanges(size_scale=(0.9, 1.1, 0.9, 1.1, 0.9, 1.1), target_shift_m=0.03),
    "tool_pusher": FamilyRanges(size_scale=(0.9, 1.1, 0.9, 1.1, 0.9, 1.1), target_shift_m=0.03),
}


def family_names() -> list[str]:
    """Tasks that have a family, in the paper's order."""
    return [t for t in TASK_MODULES if t in RANGES and t in REGISTRY]


def _mirror_pose(pose: Pose) -> Pose:
    """The pose reflected across the world x-z plane (y -> -y), the body frame reflected with it.

    The rotation S R S (S = diag(1, -1, 1)) is proper; as a quaternion (x, y, z, w) -> (-x, y, -z, w).
    """
    x, y, z = pose.position
    qx, qy, qz, qw = pose.orientation
    return Pose(position=(x, -y, z), orientation=(-qx, qy, -qz, qw))


def _move(pose: Pose, pivot: np.ndarray, yaw: float, shift: np.ndarray) -> Pose:
    """The pose turned by ``yaw`` about a vertical axis through ``pivot`` and moved by ``shift`` (x, y)."""
    q = quat_from_yaw(yaw)
    p = np.asarray(pose.position, dtype=float)
    moved = pivot + rotate(q, p - pivot)
    moved[:2] += shift
    return Pose(position=tuple(float(v) for v in moved), orientation=quat_multiply(q, pose.orientation))


def _draw(task: str, seed: int, draw: int) -> dict:
    ranges = RANGES[task]
    rng = np.random.default_rng([seed, 0xFA11, TASK_MODULES.index(task), draw])
    base = get(task).make_scene(seed)
    data = base.model_dump(mode="json")
    data["name"] = f"{task}_variant-{seed}"
    target_name = base.target.object
    lo_hi = ranges.size_scale
    scale = [float(rng.uniform(lo_hi[2 * i], lo_hi[2 * i + 1])) for i in range(3)]
    mass_k = float(rng.uniform(*ranges.mass_scale))
    fric_k = float(rng.uniform(*ranges.friction_scale))
    yaw = math.radians(float(rng.uniform(-ranges.yaw_deg, ranges.yaw_deg)))
    shift = rng.uniform(-ranges.shift_m, ranges.shift_m, size=2)
    tshift = rng.uniform(-ranges.target_shift_m, ranges.target_shift_m, size=2) if ranges.target_shift_m else None
    mirror = bool(ranges.mirror and rng.random() < 0.5)
    # drawn last, so the other draws of a family without it stay what they were
    fixture_yaw = float(rng.uniform(-ranges.fixture_yaw_deg, ranges.fixture_yaw_deg)) if ranges.fixture_yaw_deg else 0.0

    bodies = [*data["fixtures"], *data["objects"]]
    pivot = np.mean([b["pose"]["position"] for b in data["objects"]], axis=0)
    target = data["target"]
    for obj in data["objects"]:
        obj["mass"] = min(50.0, obj["mass"] * mass_k)
        obj["friction"] = min(5.0, obj["friction"] * fric_k)
        if obj["name"] != target_name or obj.get("parts") is not None:
            continue
        old = np.asarray(obj["size"], dtype=float)
        growth = old * (np.asarray(scale) - 1.0)
        obj["size"] = [float(v) for v in old + growth]
        # keep it resting (and the target pose on its support): shift by half the change of the world-z extent
        for pose in [obj["pose"]] + ([target["pose"]] if target["pose"] is not None else []):
            up = np.abs(quat_to_matrix(Pose.model_validate(pose).orientation)[2, :])
            pose["position"][2] += float(up @ growth) / 2
    for b in data["objects"]:
        b["pose"] = _move(Pose.model_validate(b["pose"]), pivot, yaw, shift).model_dump(mode="json")
    table = base.table
    for b in data["fixtures"]:
        x, y = b["pose"]["position"][:2]
        past_edge = abs(x - table.center[0]) > table.size[0] / 2 or abs(y - table.center[1]) > table.size[1] / 2
        if ranges.edge_fixtures and past_edge:
            # a fixture of the table's edge keeps to it: moved along the edge (world y) only, never turned
            b["pose"] = _move(Pose.model_validate(b["pose"]), pivot, 0.0, np.array([0.0, shift[1]]))
            b["pose"] = b["pose"].model_dump(mode="json")
        else:
            b["pose"] = _move(Pose.model_validate(b["pose"]), pivot, yaw, shift).model_dump(mode="json")
    if target["pose"] is not None:
        tp = _move(Pose.model_validate(target["pose"]), pivot, yaw, shift)
        if tshift is not None:
            tp = Pose(
                position=(tp.position[0] + tshift[0], tp.position[1] + tshift[1], tp.position[2]),
                orientation=tp.orientation,
            )
        target["pose"] = tp.model_dump(mode="json")
    else:
        c = np.asarray(target["region"]["center"], dtype=float)
        moved = pivot + rotate(quat_from_yaw(yaw), c - pivot)
        moved[:2] += shift + (tshift if tshift is not None else 0.0)
        target["region"]["center"] = [float(v) for v in moved]
    if fixture_yaw:
        turned = turn_fixtures(SceneSpec.model_validate(data), fixture_yaw).model_dump(mode="json")
        data["fixtures"] = turned["fixtures"]
        bodies = [*data["fixtures"], *data["objects"]]
    if mirror:
        for b in bodies:
            b["pose"] = _mirror_pose(Pose.model_validate(b["pose"])).model_dump(mode="json")
            for part in b.get("parts") or []:
                part["pose"] = _mirror_pose(Pose.model_validate(part["pose"])).model_dump(mode="json")
        if target["pose"] is not None:
            target["pose"] = _mirror_pose(Pose.model_validate(target["pose"])).model_dump(mode="json")
        else:
            target["region"]["center"][1] *= -1.0
        # the cameras are fitted to the table (which the family does not move): a mirrored scene keeps them
        # (reflecting a camera's pose would turn its image upside down: S R S is a proper rotation)
        table = TableSpec.model_validate(data["table"])
        data.update({k: c.model_dump(mode="json") for k, c in default_cameras(table).items()})
    return data


def make_variant(task: str, seed: int) -> SceneSpec:
    """The family variant of ``task`` for ``seed`` (a valid custom scene spec); ``KeyError`` for unknown tasks."""
    if task not in RANGES:
        raise KeyError(f"no family for task {task!r}; families: {', '.join(family_names())}")
    last: Exception | None = None
    for draw in range(MAX_DRAWS):
        try:
            return SceneSpec.model_validate(_draw(task, seed, draw))
        except ValueError as exc:  # a ValidationError, or fixtures turned into a body (turn_fixtures)
            last = exc
    raise ValueError(f"{task} family: no valid variant for seed {seed} in {MAX_DRAWS} draws; last: {last}")


def turn_fixtures(spec: SceneSpec, yaw_deg: float) -> SceneSpec:
    """The scene with its fixtures (those on the table) turned by ``yaw_deg`` about the target object's centre.

    The objects, the target and the fixture the target rests on (its pad) stay where they are: only what the object
    is pushed against turns around it, so the object keeps its distance to the fixtures' faces while the faces point
    another way (a wall turned 60 degrees). Fixtures past the table's edge (a slot) do not turn. A ``ValueError`` when
    the turned scene does not validate (a fixture turned into another body or off the table).
    """
    data = spec.model_dump(mode="json")
    data["name"] = f"{spec.name}_turned{yaw_deg:+.0f}"
    obj = spec.object(spec.target.object)
    pivot = np.asarray(obj.pose.position, dtype=float)
    tp = spec.target.pose
    table = spec.table
    for b in data["fixtures"]:
        x, y = b["pose"]["position"][:2]
        past_edge = abs(x - table.center[0]) > table.size[0] / 2 or abs(y - table.center[1]) > table.size[1] / 2
        sx, sy = b["size"][0] / 2, b["size"][1] / 2
        holds_target = tp is not None and abs(tp.position[0] - x) <= sx and abs(tp.position[1] - y) <= sy
        if past_edge or holds_target:
            continue
        moved = _move(Pose.model_validate(b["pose"]), pivot, math.radians(yaw_deg), np.zeros(2))
        b["pose"] = moved.model_dump(mode="json")
        for part in b.get("parts") or []:
            part["pose"] = _move(Pose.model_validate(part["pose"]), pivot, math.radians(yaw_deg), np.zeros(2))
            part["pose"] = part["pose"].model_dump(mode="json")
    try:
        return SceneSpec.model_validate(data)
    except ValidationError as exc:
        raise ValueError(f"{spec.name} with its fixtures turned {yaw_deg:+.0f} deg is not a valid scene: {exc}") from (
            exc
        )


def detour_scene(kind: str, seed: int) -> SceneSpec:
    """A push-around scene (seeded): the Box task's table, a box too wide to grasp and something across its way.

    The box (12-15 x 10-12 x 6 cm, both horizontal extents beyond the 8 cm opening) lies at x 0.50-0.58, y -0.24 to
    -0.20 m, heading +-0.5 rad; its target 38-44 cm away toward +y (+-0.3 rad), heading within 0.3 rad of the box's;
    across the straight way, 45-55 % of the way, turned within 25 degrees of square to it: a wall (``kind="wall"``,
    a fixture 10-16 x 2-4 x 5-8 cm) or a heavy block (``"block"``, a 50 kg movable box 8-11 x 6-9 x 8 cm that a push
    does not move). Named ``box_<kind>-<seed>``.
    """
    if kind not in ("wall", "block"):
        raise KeyError(f"no detour scene kind {kind!r}; kinds: wall, block")
    rng = np.random.default_rng([seed, 77])
    data = get("box").make_scene(seed).model_dump(mode="json")
    obj = data["objects"][0]
    obj["size"] = [float(rng.uniform(0.12, 0.15)), float(rng.uniform(0.1, 0.12)), 0.06]
    byaw = float(rng.uniform(-0.5, 0.5))
    ox, oy = float(rng.uniform(0.5, 0.58)), float(rng.uniform(-0.24, -0.2))
    obj["pose"] = Pose(position=(ox, oy, 0.03), orientation=quat_from_yaw(byaw)).model_dump(mode="json")
    dist = float(rng.uniform(0.38, 0.44))
    ang = math.pi / 2 + float(rng.uniform(-0.3, 0.3))
    tx, ty = ox + dist * math.cos(ang), oy + dist * math.sin(ang)
    tyaw = byaw + float(rng.uniform(-0.3, 0.3))
    data["target"]["pose"] = Pose(position=(tx, ty, 0.03), orientation=quat_from_yaw(tyaw)).model_dump(mode="json")
    t = float(rng.uniform(0.45, 0.55))
    cx, cy = ox + t * (tx - ox), oy + t * (ty - oy)
    q = quat_from_yaw(ang + math.pi / 2 + math.radians(float(rng.uniform(-25, 25))))
    if kind == "wall":
        size = [float(rng.uniform(0.1, 0.16)), float(rng.uniform(0.02, 0.04)), float(rng.uniform(0.05, 0.08))]
        pose = Pose(position=(cx, cy, size[2] / 2), orientation=q).model_dump(mode="json")
        data["fixtures"].append({"name": "wall", "shape": "box", "size": size, "pose": pose, "friction": 0.5})
    else:
        size = [float(rng.uniform(0.08, 0.11)), float(rng.uniform(0.06, 0.09)), 0.08]
        pose = Pose(position=(cx, cy, size[2] / 2), orientation=q).model_dump(mode="json")
        data["objects"].append(
            {"name": "block", "shape": "box", "size": size, "pose": pose, "mass": 50.0, "friction": 1.0}
        )
    data["name"] = f"box_{kind}-{seed}"
    return SceneSpec.model_validate(data)
