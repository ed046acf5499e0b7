"""Scene validation: overlapping bodies, objects off or under the table, spec files (demo/bench --spec)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from pydantic import ValidationError

from adaptpnp.benchmarks import REGISTRY, get
from adaptpnp.contracts import SceneSpec
from adaptpnp.contracts.scene import body_penetration
from adaptpnp.geometry import quat_from_yaw
from adaptpnp_cli.spec_file import SpecFileError, default_instruction, load_spec_file


def box_scene(**overrides: Any) -> dict[str, Any]:
    """One box on the default table, a target 10 cm away."""
    spec: dict[str, Any] = {
        "name": "check",
        "objects": [
            {"name": "box", "size": [0.2, 0.12, 0.06], "pose": {"position": [0.5, -0.1, 0.03]}, "mass": 0.5},
        ],
        "camera": {"extrinsics": {"position": [0.5, 0.0, 1.2], "orientation": [1, 0, 0, 0]}},
        "target": {"object": "box", "pose": {"position": [0.5, 0.0, 0.03]}},
    }
    spec.update(overrides)
    return spec


def obj(name: str, position: list[float], size: list[float] | None = None, **kw: Any) -> dict[str, Any]:
    return {"name": name, "size": size or [0.2, 0.12, 0.06], "pose": {"position": position, **kw}, "mass": 0.5}


def rejected(spec: dict[str, Any]) -> str:
    with pytest.raises(ValidationError) as info:
        SceneSpec.model_validate(spec)
    return str(info.value)


def test_every_benchmark_scene_is_still_valid() -> None:
    for name, task in REGISTRY.items():
        for seed in (0, 1, 1000, 2000, 2009):
            assert SceneSpec.model_validate(task.make_scene(seed).model_dump(mode="json")).name, name


def test_overlapping_objects_are_rejected_naming_both() -> None:
    msg = rejected(box_scene(objects=[obj("box", [0.5, -0.1, 0.03]), obj("crate", [0.55, -0.05, 0.03])]))
    assert "'box'" in msg and "'crate'" in msg and "overlap" in msg


def test_touching_objects_are_accepted() -> None:
    SceneSpec.model_validate(box_scene(objects=[obj("box", [0.5, -0.1, 0.03]), obj("crate", [0.7, -0.1, 0.03])]))
    # a box standing on another box is touching too
    SceneSpec.model_validate(box_scene(objects=[obj("box", [0.5, -0.1, 0.03]), obj("crate", [0.5, -0.1, 0.09])]))


def test_turned_boxes_are_checked_by_their_real_shape() -> None:
    """Two boxes whose axis-aligned bounds overlap but which are apart once turned: accepted; closer: rejected."""
    turned = list(quat_from_yaw(math.radians(45)))
    a = obj("box", [0.5, -0.1, 0.03], size=[0.1, 0.1, 0.06], orientation=turned)
    far = obj("crate", [0.5 + 0.075, -0.1 + 0.075, 0.03], size=[0.1, 0.1, 0.06], orientation=turned)
    SceneSpec.model_validate(box_scene(objects=[a, far]))  # 10.6 cm apart along their own axis: a 0.6 cm gap
    near = obj("crate", [0.5 + 0.06, -0.1 + 0.06, 0.03], size=[0.1, 0.1, 0.06], orientation=turned)
    assert "overlap" in rejected(box_scene(objects=[a, near]))


def test_object_penetrating_a_fixture_is_rejected() -> None:
    wall = {"name": "wall", "size": [0.05, 0.6, 0.3], "pose": {"position": [0.55, -0.1, 0.15]}}
    msg = rejected(box_scene(fixtures=[wall]))
    assert "fixture 'wall'" in msg and "object 'box'" in msg


def test_cylinder_penetration_uses_its_round_shape() -> None:
    spec = SceneSpec.model_validate(
        box_scene(
            objects=[
                {
                    "name": "can",
                    "shape": "cylinder",
                    "size": [0.1, 0.1, 0.1],
                    "pose": {"position": [0.5, 0.0, 0.05]},
                    "mass": 0.2,
                },
                obj("box", [0.5 + 0.05 + 0.03 + 0.01, 0.1, 0.03], size=[0.06, 0.06, 0.06]),
            ]
        )
    )
    can, box = spec.object("can"), spec.object("box")
    assert body_penetration(can, box) < 0.0  # corner-to-corner their bounding boxes overlap by 1 cm; the can does not


@pytest.mark.parametrize(
    ("position", "words"),
    [
        ([0.5, 0.0, -0.5], "below the table top"),
        ([50.0, 0.0, 0.03], "not over the table"),
        ([0.5, 0.9, 0.03], "not over the table"),
        ([0.5, 0.0, 3.0], "above the table top"),
    ],
)
def test_objects_must_rest_on_the_table(position: list[float], words: str) -> None:
    msg = rejected(box_scene(objects=[obj("box", position)]))
    assert words in msg and "'box'" in msg


def test_the_gateway_answers_422_naming_the_overlapping_bodies(tmp_path: Path) -> None:
    from adaptpnp_cli.embedded import EmbeddedStack

    bad = box_scene(objects=[obj("box", [0.5, -0.1, 0.03]), obj("crate", [0.55, -0.05, 0.03])])
    with EmbeddedStack(tmp_path) as stack:
        answer = stack.http.post("/v1/tasks", json={"instruction": "x", "scene": {"spec": bad}})
    assert answer.status_code == 422
    assert "'box'" in answer.json()["detail"] and "'crate'" in answer.json()["detail"]


def test_spec_files_load_bare_specs_and_task_bodies(tmp_path: Path) -> None:
    spec = get("box").make_scene(3)
    bare = tmp_path / "bare.json"
    bare.write_text(spec.model_dump_json())
    loaded, instruction, options = load_spec_file(bare)
    assert loaded == spec and instruction is None and options == {}
    assert "box" in default_instruction(loaded)
    body = tmp_path / "body.json"
    body.write_text(
        json.dumps({"instruction": "push it", "scene": {"spec": spec.model_dump(mode="json")}, "options": {"seed": 7}})
    )
    assert load_spec_file(body)[1:] == ("push it", {"seed": 7})
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps(box_scene(objects=[obj("box", [0.5, 0.0, -0.5])])))
    with pytest.raises(SpecFileError, match="below the table top"):
        load_spec_file(broken)
    with pytest.raises(SpecFileError, match="cannot read"):
        load_spec_file(tmp_path / "missing.json")
