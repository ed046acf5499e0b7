"""Scenes and requests the twin tests share."""

from __future__ import annotations

from typing import Any

from adaptpnp.benchmarks import get
from adaptpnp.contracts import FixtureSpec, ObjectSpec, PlanStep, Pose, SampleRequest, SceneSpec
from adaptpnp_cli import bench_twin as bench

#: The walking skeleton's lying box, which these tests' numbers are written for (the Box benchmark's box grew).
SKELETON_BOX_SIZE = (0.16, 0.12, 0.06)


def box_scene(seed: int = 0) -> SceneSpec:
    """The Box benchmark scene's layout with the walking skeleton's 0.16 x 0.12 x 0.06 m box, lying."""
    spec = get("box").make_scene(seed)
    box, target = spec.objects[0], spec.target.pose
    assert target is not None
    half = SKELETON_BOX_SIZE[2] / 2
    pose = Pose(position=(box.pose.position[0], box.pose.position[1], half), orientation=target.orientation)
    if box.pose.orientation[2] ** 2 + box.pose.orientation[3] ** 2 > 1 - 1e-9:  # lying: keep its heading
        pose = Pose(position=pose.position, orientation=box.pose.orientation)
    obj = box.model_copy(update={"size": SKELETON_BOX_SIZE, "mass": 0.5, "friction": 0.5, "pose": pose})
    goal = target.model_copy(update={"position": (target.position[0], target.position[1], half)})
    return spec.model_copy(update={"objects": [obj], "target": spec.target.model_copy(update={"pose": goal})})


def push_request(spec: SceneSpec | None = None, **overrides: Any) -> SampleRequest:
    """A push request for the box around its target (no renders unless asked)."""
    spec = spec or box_scene()
    assert spec.target.pose is not None
    fields: dict[str, Any] = {
        "scene": spec,
        "step": PlanStep(primitive="push", object="box", params={"place": "target"}),
        "anchor": spec.target.pose.position,
        "n_candidates": 64,
        "chunk_size": 16,
        "render": False,
        "seed": 7,
    }
    fields.update(overrides)
    return SampleRequest(**fields)


def clutter_scene(seed: int = 0, extra: int = 5) -> SceneSpec:
    """The Box scene with ``extra`` small movable blocks and a wall fixture (six objects by default)."""
    return bench.clutter_scene(seed, extra)


def edge_scene() -> SceneSpec:
    """The Box scene plus a 10 x 10 x 8 cm block fixture at (0.60, 0.30) and a tall thin movable pole."""
    spec = box_scene()
    data = spec.model_dump(mode="json")
    block = FixtureSpec(name="block", size=(0.10, 0.10, 0.08), pose=Pose(position=(0.60, 0.30, 0.04)))
    pole = ObjectSpec(name="pole", size=(0.03, 0.03, 0.20), mass=0.2, pose=Pose(position=(0.30, 0.40, 0.10)))
    data["fixtures"] = [block.model_dump(mode="json")]
    data["objects"].append(pole.model_dump(mode="json"))
    data["name"] = "box-edge"
    return SceneSpec.model_validate(data)
