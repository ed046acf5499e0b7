"""Tip-onto-a-pad scenes: a box lying too wide to grasp whose target stands it on a raised pad, generated per seed,
and their measurement through the API.

A tip-pad scene is the Box task's table and camera with one box lying flat, wider than the gripper opens both ways
(14-18 x 9-11 cm, 6.0-6.5 cm tall), and a 1.2 cm pad (a fixture) ahead of its long side, 1-4 cm away; the target
stands the box on that long side on the pad, 6.0-6.5 cm across (it fits the gripper there), turned up to 20 degrees.
A pad at most a third of the box's height is a step the rotate skill stands the box up onto
(:func:`adaptpnp.pivot.find_stop`); the offline planner's ``tip_then_place_on_pad`` then grasps it and carries it to
the target on the pad. The pad is 1.2 cm, not 2: over a 2 cm step a 6.3 cm box's balance angle is 77 degrees and
the stand-up fell back flat in 3 of 3 direct tries (seeds 0, 1, 3; 68-70 degrees over 1.2 cm: 3 of 3 stood up).

    python -m adaptpnp_cli.pad_scenes export --seed 3 --out pad3.json   # a POST /v1/tasks body
    python -m adaptpnp_cli.pad_scenes measure --seeds 0-4                # episodes, a table
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from adaptpnp.benchmarks import get
from adaptpnp.geometry import quat_from_axis_angle, quat_from_yaw, quat_multiply
from adaptpnp_cli.embedded import seed_range

#: The pad: footprint (x, y) and height, metres, and its centre.
PAD_SIZE = (0.30, 0.20, 0.012)
PAD_CENTER = (0.50, 0.14)
#: Box extents drawn uniformly: length (x), width (y, the side it is stood on), height (z), metres.
BOX_RANGES = ((0.14, 0.18), (0.09, 0.11), (0.060, 0.065))
#: Gap between the box's long side and the pad's near face, metres.
GAP_RANGE = (0.01, 0.04)
#: Largest heading of the target (turned about world z from the box's), radians.
TARGET_TURN_RAD = math.radians(20.0)


def pad_scene(seed: int, *, friction: float = 0.8, mass: float = 0.4) -> dict[str, Any]:
    """A ``POST /v1/tasks`` body for ``seed`` (the module docstring gives the ranges)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 31]))
    spec = get("box").make_scene(seed).model_dump(mode="json")
    top = spec["table"]["height"]
    size = [float(rng.uniform(lo, hi)) for lo, hi in BOX_RANGES]
    gap = float(rng.uniform(*GAP_RANGE))
    near_face = PAD_CENTER[1] - PAD_SIZE[1] / 2
    x = PAD_CENTER[0] + float(rng.uniform(-0.04, 0.04))
    y = near_face - gap - size[1] / 2
    tx = PAD_CENTER[0] + float(rng.uniform(-0.05, 0.05))
    ty = near_face + size[2] / 2 + float(rng.uniform(0.02, 0.06))
    turn = float(rng.uniform(-TARGET_TURN_RAD, TARGET_TURN_RAD))
    # standing on its long side (body y down): turned -90 degrees about x, then about world z
    stand = quat_multiply(quat_from_yaw(turn), quat_from_axis_angle((1.0, 0.0, 0.0), -math.pi / 2))
    spec["name"] = f"tip-pad-{seed}"
    spec["fixtures"] = [
        {
            "name": "pad",
            "shape": "box",
            "size": list(PAD_SIZE),
            "pose": {"position": [*PAD_CENTER, top + PAD_SIZE[2] / 2], "orientation": [0.0, 0.0, 0.0, 1.0]},
            "friction": 0.5,
            "color": [0.3, 0.3, 0.35, 1.0],
        }
    ]
    spec["objects"] = [
        {
            "name": "box",
            "shape": "box",
            "size": size,
            "pose": {"position": [x, y, top + size[2] / 2], "orientation": [0.0, 0.0, 0.0, 1.0]},
            "friction": friction,
            "mass": mass,
            "color": [0.85, 0.35, 0.2, 1.0],
        }
    ]
    spec["target"] = {
        "object": "box",
        "pose": {"position": [tx, ty, top + PAD_SIZE[2] + size[1] / 2], "orientation": [float(c) for c in stand]},
    }
    return {
        "instruction": "Stand the box on the pad at the translucent target pose.",
        "scene": {"spec": spec},
        "options": {"seed": seed},
    }


def measure(seeds: list[int], out: Path | None = None) -> list[dict[str, Any]]:
    """Run every seed's tip-pad scene through the embedded stack (offline planner); one row per episode."""
    from adaptpnp_cli.embedded import EmbeddedStack, episode_row

    rows = []
    with tempfile.TemporaryDirectory() as tmp, EmbeddedStack(Path(tmp), planner_backend="offline") as stack:
        for seed in seeds:
            t0 = time.perf_counter()
            task = stack.run(stack.submit(pad_scene(seed)))
            row = {"seed": seed, **episode_row(stack, task, t0)}
            rows.append(row)
            print(json.dumps(row), flush=True)
    if out is not None:
        out.write_text(json.dumps(rows, indent=1) + "\n")
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m adaptpnp_cli.pad_scenes", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    ex = sub.add_parser("export", help="write one tip-pad scene's POST /v1/tasks body")
    ex.add_argument("--seed", type=int, default=0)
    ex.add_argument("--out")
    me = sub.add_parser("measure", help="run tip-pad scenes through the embedded API (offline planner)")
    me.add_argument("--seeds", default="0-4", help="a range 'a-b' or a list 'a,b,c'")
    me.add_argument("--out")
    args = ap.parse_args(argv)
    if args.cmd == "export":
        text = json.dumps(pad_scene(args.seed), indent=1)
        if args.out:
            Path(args.out).write_text(text + "\n")
        else:
            print(text)
        return 0
    rows = measure(seed_range(args.seeds), Path(args.out) if args.out else None)
    print(f"tip-pad: {sum(r['success'] for r in rows)}/{len(rows)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
