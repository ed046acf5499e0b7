"""Scenes with a mesh object from the shipped assets, generated per seed, and their measurement through the API.

A mesh scene is the Box task's table and camera with one mesh object (a named asset of :mod:`adaptpnp.assets`)
in place of the box: it rests in one of its stable resting poses (trimesh's; the one nearest the asset's upright
orientation unless ``rest`` picks another) where the Box task's box starts, (0.45, -0.10) m +-5 cm, at a uniform
heading; its target pose is the same resting pose where the Box task's target is, (0.52, 0.10) m +-5 cm, turned
up to 45 degrees from the start heading.

    python -m adaptpnp_cli.mesh_scenes export --asset duck --seed 3 --out duck3.json   # a POST /v1/tasks body
    python -m adaptpnp_cli.mesh_scenes measure --assets duck,bunny,stone --seeds 0-4    # episodes, a table
    python -m adaptpnp_cli.mesh_scenes measure --assets bunny --seeds 0-4 --rest 0      # on its likeliest pose
    python -m adaptpnp_cli.mesh_scenes rotations --assets duck,bunny,teddy             # the rotate skill, directly
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from adaptpnp.assets import MeshError, nearest_resting, resting_poses
from adaptpnp.benchmarks import get
from adaptpnp.contracts.scene import MeshSpec
from adaptpnp.geometry import with_heading
from adaptpnp_cli.embedded import seed_range

#: Start and target centres (the Box task's), each jittered uniformly by +-JITTER_M in x and y.
START_CENTER = (0.45, -0.10)
TARGET_CENTER = (0.52, 0.10)
JITTER_M = 0.05
#: The largest heading change (radians) between start and target (the start heading is uniform).
TARGET_TURN_RAD = math.radians(45.0)


def mesh_scene(
    asset: str | dict[str, Any],
    seed: int,
    *,
    scale: float = 1.0,
    mass: float = 0.2,
    friction: float = 0.8,
    rest: int | None = None,
    name: str | None = None,
) -> dict[str, Any]:
    """A ``POST /v1/tasks`` body: the mesh on the Box table, resting in its ``rest``-th most probable stable pose
    (None: the one nearest its upright orientation), start and target pose drawn from ``seed`` (the module
    docstring gives the ranges). ``asset``: a named asset, or a whole ``MeshSpec`` as a dict (inline data)."""
    mesh_json: dict[str, Any] = {"asset": asset, "scale": scale} if isinstance(asset, str) else dict(asset)
    mesh = MeshSpec.model_validate(mesh_json)
    extents = [float(e) for e in mesh.load().extents]
    poses = resting_poses(mesh)
    pose = nearest_resting(mesh, (0.0, 0.0, 0.0, 1.0))[1] if rest is None else poses[min(rest, len(poses) - 1)]
    rng = np.random.default_rng(np.random.SeedSequence([seed, 12]))
    spec = get("box").make_scene(seed).model_dump(mode="json")
    top = spec["table"]["height"]
    x, y = START_CENTER[0] + rng.uniform(-JITTER_M, JITTER_M), START_CENTER[1] + rng.uniform(-JITTER_M, JITTER_M)
    tx = TARGET_CENTER[0] + rng.uniform(-JITTER_M, JITTER_M)
    ty = TARGET_CENTER[1] + rng.uniform(-JITTER_M, JITTER_M)
    yaw = rng.uniform(-math.pi, math.pi)
    tyaw = yaw + rng.uniform(-TARGET_TURN_RAD, TARGET_TURN_RAD)
    if name is None:
        stem = asset.lower().split(".")[0] if isinstance(asset, str) else "mesh"
        name = "".join(c for c in stem if c.isalnum() or c == "_")[:32] or "mesh"
        name = name if name[0].isalpha() else f"m{name}"[:32]
    spec["name"] = f"mesh-{name}-{seed}"
    spec["objects"] = [
        {
            "name": name,
            "shape": "mesh",
            "mesh": mesh_json,
            "size": extents,
            "pose": {"position": [x, y, top + pose.height], "orientation": list(with_heading(pose.orientation, yaw))},
            "friction": friction,
            "mass": mass,
            "color": [0.9, 0.75, 0.15, 1.0],
        }
    ]
    spec["target"] = {
        "object": name,
        "pose": {"position": [tx, ty, top + pose.height], "orientation": list(with_heading(pose.orientation, tyaw))},
    }
    return {
        "instruction": f"Move the {name} to the translucent target pose.",
        "scene": {"spec": spec},
        "options": {"seed": seed},
    }


def measure(
    assets: list[str], seeds: list[int], out: Path | None = None, *, rest: int | None = None
) -> list[dict[str, Any]]:
    """Run every asset x seed mesh scene through the embedded stack (offline planner); one row per episode.
    ``rest``: the resting pose by probability (0: the likeliest), else the one nearest upright."""
    from adaptpnp_cli.embedded import EmbeddedStack, episode_row

    rows = []
    with tempfile.TemporaryDirectory() as tmp, EmbeddedStack(Path(tmp), planner_backend="offline") as stack:
        for asset in assets:
            for seed in seeds:
                t0 = time.perf_counter()
                task = stack.run(stack.submit(mesh_scene(asset, seed, rest=rest)))
                rest_name = "nearest upright" if rest is None else rest
                row = {"asset": asset, "seed": seed, "rest": rest_name, **episode_row(stack, task, t0)}
                rows.append(row)
                print(json.dumps(row), flush=True)
    if out is not None:
        out.write_text(json.dumps(rows, indent=1) + "\n")
    return rows


def rotations(assets: list[str], seed: int = 0, *, starts: int = 4, max_deg: float = 115.0) -> list[dict[str, Any]]:
    """Drive the executor's rotate skill from each of an asset's ``starts`` likeliest resting poses onto every other
    one at most ``max_deg`` away (the sub-goal at the mesh's place and heading); one row per rotation."""
    from adaptpnp.contracts import SceneSpec
    from adaptpnp.contracts.common import Pose
    from adaptpnp.contracts.execution import StepRequest
    from adaptpnp.contracts.plan import PlanStep, Primitive
    from adaptpnp.geometry import heading_of, up_in_body
    from adaptpnp.sim.world import World
    from services.executor.arm import Arm
    from services.executor.skills import run_step
    from services.executor.skills.tipping import mesh_tip_plans

    rows = []
    for asset in assets:
        poses = resting_poses(MeshSpec.model_validate({"asset": asset}))
        ups = [up_in_body(r.orientation) for r in poses]
        for i in range(min(starts, len(poses))):
            for j in range(len(poses)):
                angle = math.degrees(math.acos(float(np.clip(ups[i] @ ups[j], -1.0, 1.0))))
                if j == i or angle > max_deg:
                    continue
                spec = SceneSpec.model_validate(mesh_scene(asset, seed, rest=i)["scene"]["spec"])
                obj = spec.objects[0]
                world = World(spec)
                arm = Arm(world, seed=seed)
                try:
                    world.settle(max_steps=240)
                    start = world.get_pose(obj.name)
                    goal = Pose(
                        position=(*start.position[:2], poses[j].height),
                        orientation=with_heading(poses[j].orientation, heading_of(start.orientation)),
                    )
                    plan = mesh_tip_plans(obj, start, goal)
                    step = PlanStep(primitive=Primitive.rotate, object=obj.name, params={"place": "target"})
                    result = run_step(world, arm, StepRequest(step_id="r", step=step, subgoal=goal))
                    now = up_in_body(world.get_pose(obj.name).orientation)
                    moved = np.asarray(world.get_pose(obj.name).position[:2]) - np.asarray(start.position[:2])
                finally:
                    arm.close()
                    world.close()
                row = {
                    "asset": asset,
                    "from": i,
                    "to": j,
                    "angle_deg": round(angle),
                    "stands_up": bool(plan and plan[0].stands_up),
                    "success": result.success,
                    "code": result.code.value if result.code else None,
                    "rests_on": int(np.argmax([float(now @ u) for u in ups])),
                    "moved_cm": round(float(np.linalg.norm(moved)) * 100, 1),
                }
                rows.append(row)
                print(json.dumps(row), flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m adaptpnp_cli.mesh_scenes", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    ex = sub.add_parser("export", help="write one mesh scene's POST /v1/tasks body")
    ex.add_argument("--asset", default="duck")
    ex.add_argument("--seed", type=int, default=0)
    ex.add_argument("--scale", type=float, default=1.0)
    ex.add_argument("--out")
    ex.add_argument("--rest", type=int, help="resting pose by probability, 0 the likeliest (default: nearest upright)")
    me = sub.add_parser("measure", help="run asset x seed mesh scenes through the embedded API (offline planner)")
    me.add_argument("--assets", default="duck,bunny,stone")
    me.add_argument("--seeds", default="0-4", help="a range 'a-b' or a list 'a,b,c'")
    me.add_argument("--out")
    me.add_argument("--rest", type=int, help="resting pose by probability, 0 the likeliest (default: nearest upright)")
    ro = sub.add_parser("rotations", help="drive the rotate skill between an asset's resting poses (no API)")
    ro.add_argument("--assets", default="duck,bunny,teddy")
    ro.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    try:
        if args.cmd == "rotations":
            rows = rotations(args.assets.split(","), args.seed)
            for kind, mine in (
                ("tip down", [r for r in rows if not r["stands_up"]]),
                ("stand up", [r for r in rows if r["stands_up"]]),
            ):
                print(f"{kind}: {sum(r['success'] for r in mine)}/{len(mine)} accepted")
            return 0
        if args.cmd == "export":
            text = json.dumps(mesh_scene(args.asset, args.seed, scale=args.scale, rest=args.rest), indent=1)
            if args.out:
                Path(args.out).write_text(text + "\n")
            else:
                print(text)
            return 0
        out = Path(args.out) if args.out else None
        rows = measure(args.assets.split(","), seed_range(args.seeds), out, rest=args.rest)
    except MeshError as exc:
        print(exc, file=sys.stderr)
        return 2
    for asset in dict.fromkeys(r["asset"] for r in rows):
        mine = [r for r in rows if r["asset"] == asset]
        print(f"{asset}: {sum(r['success'] for r in mine)}/{len(mine)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
