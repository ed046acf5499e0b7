"""Generated boxes pushed by the push skill directly: success per class of size, mass, friction and up axis.

``python -m adaptpnp_cli.push_boxes --seeds 0-23`` draws one box per seed (extents 8-30 cm, resting on its
largest face; 0.2-3 kg; friction 0.3-0.9; described with body z, y or x up), puts it at the Box task's start of
that seed and pushes it to that seed's target (1.5 cm / 5 deg, the push's default request), then prints one line
per box and the successes per class. Runs for minutes: under the heavy lock (docs/executor.md has the numbers).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import defaultdict

import numpy as np

from adaptpnp.benchmarks import get
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import SceneSpec
from adaptpnp.geometry import quat_from_axis_angle, quat_from_yaw, quat_multiply, yaw_of
from adaptpnp.sim.world import World
from adaptpnp_cli.embedded import seed_range
from services.executor.arm import Arm
from services.executor.skills.base import orientation_error, position_error
from services.executor.skills.push import push

#: Body relabellings: the same box with its up axis along body z, y or x (the size permuted to match).
RELABEL = {
    "z": ((0, 1, 2), (0.0, 0.0, 0.0, 1.0)),
    "y": ((0, 2, 1), quat_from_axis_angle((1.0, 0.0, 0.0), math.pi / 2)),
    "x": ((2, 1, 0), quat_from_axis_angle((0.0, 1.0, 0.0), -math.pi / 2)),
}


def generated_box(seed: int) -> tuple[SceneSpec, dict[str, str]]:
    """The Box scene of ``seed`` with a box drawn from ``seed``, and the classes it falls in."""
    rng = np.random.default_rng([seed, 0xB0C6])
    ext = sorted((float(e) for e in rng.uniform(0.08, 0.30, size=3)), reverse=True)
    size = (ext[0], ext[1], ext[2])  # lying on its largest face: the smallest extent up
    mass, friction = float(rng.uniform(0.2, 3.0)), float(rng.uniform(0.3, 0.9))
    label = ("z", "y", "x")[int(rng.integers(3))]
    order, relabel = RELABEL[label]
    spec = get("box").make_scene(seed)
    box = spec.objects[0]
    heading = quat_from_yaw(yaw_of(box.pose.orientation))
    start = Pose(position=(*box.pose.position[:2], size[2] / 2), orientation=quat_multiply(heading, relabel))
    assert spec.target.pose is not None
    goal = Pose(
        position=(*spec.target.pose.position[:2], size[2] / 2),
        orientation=quat_multiply(spec.target.pose.orientation, relabel),
    )
    obj = box.model_copy(
        update={"size": tuple(size[i] for i in order), "pose": start, "mass": mass, "friction": friction}
    )
    classes = {
        "size": "long side < 19 cm" if size[0] < 0.19 else "long side >= 19 cm",
        "mass": "< 1 kg" if mass < 1.0 else ("1-2 kg" if mass < 2.0 else ">= 2 kg"),
        "friction": "friction < 0.6" if friction < 0.6 else "friction >= 0.6",
        "up": f"body {label} up",
    }
    scene = spec.model_copy(update={"objects": [obj], "target": spec.target.model_copy(update={"pose": goal})})
    return scene, classes


def run(seed: int) -> tuple[bool, str, dict[str, str]]:
    """Push the box of ``seed`` to its target; (success within 1.5 cm / 5 deg, a report line, its classes)."""
    spec, classes = generated_box(seed)
    obj, goal = spec.objects[0], spec.target.pose
    assert goal is not None
    world = World(spec)
    arm = Arm(world, seed=seed)
    world.settle(max_steps=240)
    t0 = time.monotonic()
    try:
        result = push(world, arm, obj.name, goal, seed=seed)
        pose = world.get_pose(obj.name)
        d = position_error(pose, goal, planar=True)
        e = math.degrees(orientation_error(obj, pose, goal))
    finally:
        arm.close()
        world.close()
    ok = result.success and d <= 0.015 + 1e-9 and e <= 5.0 + 1e-9
    size = "x".join(f"{s * 100:.0f}" for s in obj.size)
    why = "" if ok else f" [{result.code.value if result.code else 'reported success'}]"
    line = (
        f"seed {seed}: {size} cm, {obj.mass:.2f} kg, mu {obj.friction:.2f}, {classes['up']}: "
        f"{'ok' if ok else 'FAIL'} {d * 100:.1f} cm {e:.1f} deg, {result.actions} pushes, "
        f"{time.monotonic() - t0:.0f} s{why}"
    )
    return ok, line, classes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0-23", help="box seeds, e.g. 0-23 or 3,5")
    args = parser.parse_args(argv)
    tally: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    total = 0
    seeds = seed_range(args.seeds)
    for seed in seeds:
        ok, line, classes = run(seed)
        print(line, flush=True)
        total += ok
        for value in classes.values():
            tally[value][0] += ok
            tally[value][1] += 1
    for value, (good, n) in sorted(tally.items()):
        print(f"{value}: {good}/{n}")
    print(f"all: {total}/{len(seeds)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
