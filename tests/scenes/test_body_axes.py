"""Body-axis conventions removed: a box described with its axes in any order is the benchmark's box.

Every proper relabelling of a box's body frame (the 24 rotations by multiples of 90 degrees) describes the same
physical box; after validation as a custom scene (the API's entry) the scene must be the benchmark's (same size,
same orientation up to the box's symmetries, body z up where the benchmark's is up).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from adaptpnp.benchmarks import get
from adaptpnp.contracts import SceneSpec
from adaptpnp.contracts.jobs import CustomScene
from adaptpnp.geometry import matrix_to_quat, quat_to_matrix, symmetric_orientation_error


def rotations_90() -> list[np.ndarray]:
    """The 24 signed permutation matrices with determinant +1."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            m = np.zeros((3, 3))
            for row, (col, sg) in enumerate(zip(perm, signs, strict=True)):
                m[row, col] = sg
            if np.linalg.det(m) > 0:
                out.append(m)
    return out


def described_with(spec: SceneSpec, name: str, q: np.ndarray) -> dict:
    """The scene with object ``name`` described in the body frame B' = B q (size permuted to match)."""
    data = spec.model_dump(mode="json")
    obj = next(o for o in data["objects"] if o["name"] == name)
    size = np.asarray(obj["size"])
    obj["size"] = [float(size[int(np.argmax(np.abs(q[:, j])))]) for j in range(3)]
    for pose in [obj["pose"]] + ([data["target"]["pose"]] if data["target"]["object"] == name else []):
        pose["orientation"] = list(matrix_to_quat(quat_to_matrix(pose["orientation"]) @ q))
    return data


@pytest.mark.parametrize(("task", "seed"), [("box", 3), ("edge", 1), ("wall", 2)])
def test_every_relabelling_validates_to_the_benchmark_box(task: str, seed: int) -> None:
    spec = get(task).make_scene(seed)
    name = spec.target.object
    ref = spec.object(name)
    for q in rotations_90():
        got = CustomScene.model_validate({"spec": described_with(spec, name, q)}).spec
        obj = got.object(name)
        assert obj.size == pytest.approx(ref.size), q
        err = symmetric_orientation_error(obj.pose.orientation, ref.pose.orientation, ref.symmetries())
        assert math.degrees(err) < 1e-3, q
        terr = symmetric_orientation_error(got.target.pose.orientation, spec.target.pose.orientation, ref.symmetries())
        assert math.degrees(terr) < 1e-3, q
        # which way body z points decides the planner's 'upright': it must match the benchmark's
        assert (quat_to_matrix(obj.pose.orientation)[2, 2] > 0.98) == (
            quat_to_matrix(ref.pose.orientation)[2, 2] > 0.98
        )
        assert CustomScene.model_validate({"spec": got.model_dump(mode="json")}).spec == got  # idempotent
        # specs the services build mid-episode are never relabelled
        assert SceneSpec.model_validate(described_with(spec, name, q)).object(name).size == pytest.approx(
            described_with(spec, name, q)["objects"][[o.name for o in spec.objects].index(name)]["size"]
        )


def test_a_card_with_its_thin_axis_along_body_y_succeeds_like_the_benchmark_card(tmp_path: Path) -> None:
    """End to end through the API (embedded stack, offline planner): Edge seed 2, card thin axis along body y."""
    from adaptpnp_cli.embedded import EmbeddedStack

    spec = get("edge").make_scene(2)
    q = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # body y' = old z: the 1.5 cm axis is now body y
    permuted = described_with(spec, "card", q)
    assert permuted["objects"][0]["size"][1] == pytest.approx(spec.object("card").size[2])
    outcomes = []
    with EmbeddedStack(tmp_path, planner_backend="offline") as stack:
        for scene in (spec.model_dump(mode="json"), permuted):
            body = {"instruction": get("edge").instruction, "scene": {"spec": scene}, "options": {"seed": 2}}
            outcomes.append(stack.run(stack.submit(body)).result)
    assert outcomes[0].success and outcomes[1].success
    # the relabelled quaternion equals the benchmark's only to rounding, so the physics may differ by a hair
    assert outcomes[0].position_error_m == pytest.approx(outcomes[1].position_error_m, abs=0.005)
