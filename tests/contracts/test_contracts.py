"""The wire contracts validate what they promise: units, quaternions, scene sanity, symmetry-aware errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pydantic import ValidationError

from adaptpnp.benchmarks import get, names
from adaptpnp.contracts import ErrorCode, PlanSkeleton, Pose, SceneSpec, TaskCreate, check_plan
from adaptpnp.contracts.plan import InvalidPlanError
from adaptpnp.contracts.scene import orientation_error_deg
from adaptpnp.geometry import quat_from_axis_angle, quat_from_yaw, quat_multiply


def test_pose_normalises_quaternion_and_rejects_zero_and_nan() -> None:
    p = Pose(position=(0.1, 0.2, 0.3), orientation=(0, 0, 0, 2))
    assert p.orientation == (0.0, 0.0, 0.0, 1.0)
    with pytest.raises(ValidationError, match="zero norm"):
        Pose(position=(0, 0, 0), orientation=(0, 0, 0, 0))
    with pytest.raises(ValidationError, match="finite"):
        Pose(position=(math.nan, 0, 0))
    with pytest.raises(ValidationError):
        Pose(position=(0, 0))  # type: ignore[arg-type]


def test_validating_a_pose_again_changes_no_bit() -> None:
    """Normalising is idempotent: a unit quaternion (to rounding) is kept as given, so JSON round trips are exact."""
    rng = np.random.default_rng(0)
    for _ in range(2000):
        q = quat_multiply(quat_from_yaw(float(rng.uniform(-3, 3))), quat_from_axis_angle(rng.normal(size=3), 0.7))
        once = Pose(position=(0.0, 0.0, 0.0), orientation=q)
        twice = Pose.model_validate_json(once.model_dump_json())
        assert twice.orientation == once.orientation
        assert abs(sum(c * c for c in once.orientation) - 1.0) < 1e-15


def test_every_benchmark_spec_round_trips_through_json_bit_for_bit() -> None:
    for name in names():
        for seed in range(10):
            spec = get(name).make_scene(seed)
            assert SceneSpec.model_validate_json(spec.model_dump_json()) == spec, (name, seed)


def _box_spec() -> dict:
    return get("box").make_scene(0).model_dump(mode="json")


def test_scene_round_trips_through_json() -> None:
    spec = get("box").make_scene(3)
    again = SceneSpec.model_validate_json(spec.model_dump_json())
    assert again == spec


def test_benchmark_reset_is_seeded() -> None:
    assert get("box").make_scene(5) == get("box").make_scene(5)
    assert get("box").make_scene(5) != get("box").make_scene(6)
    assert "box" in names()
    with pytest.raises(KeyError, match=r"known benchmarks: .*box"):
        get("nope")


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda s: s["objects"][0].update(size=[0.1, -0.1, 0.1]), "greater than 0"),
        (lambda s: s["objects"][0]["pose"].update(orientation=[0, 0, 0, 0]), "zero norm"),
        (lambda s: s["objects"][0]["pose"].update(position=[0.5, 0.0, 0.0]), "into the table"),
        (lambda s: s["target"].update(object="ghost"), "not one of the movable objects"),
        (lambda s: s["objects"].append(dict(s["objects"][0])), "unique"),
        (
            lambda s: s["target"].update(region={"center": [0.5, 0, 0.05], "half_extents": [0.1, 0.1, 0.1]}),
            "exactly one",
        ),
    ],
)
def test_malformed_scenes_are_rejected_with_a_reason(mutate, message: str) -> None:
    spec = _box_spec()
    mutate(spec)
    with pytest.raises(ValidationError, match=message):
        SceneSpec.model_validate(spec)


def test_nan_in_json_is_rejected() -> None:
    spec = _box_spec()
    spec["objects"][0]["mass"] = float("nan")
    raw = json.dumps(spec)  # Python's json writes the NaN literal, as a careless client would
    assert '"mass": NaN' in raw
    with pytest.raises(ValidationError):
        SceneSpec.model_validate_json(raw)


def test_default_tolerances_are_3cm_and_10deg() -> None:
    spec = get("box").make_scene(0)
    assert spec.target.tolerances.position_m == 0.03
    assert spec.target.tolerances.orientation_deg == 10.0


def test_orientation_error_is_geodesic_and_symmetry_aware() -> None:
    box = get("box").make_scene(0).objects[0]
    q = quat_from_yaw(0.3)
    assert orientation_error_deg(box, q, q) == pytest.approx(0.0, abs=1e-6)
    # a box turned 180 degrees about z is aligned
    assert orientation_error_deg(box, quat_multiply(quat_from_yaw(math.pi), q), q) == pytest.approx(0.0, abs=1e-4)
    # ... and so is one flipped about its x axis (a cuboid's 180-degree symmetries)
    flipped = quat_multiply(q, quat_from_axis_angle((1, 0, 0), math.pi))
    assert orientation_error_deg(box, flipped, q) == pytest.approx(0.0, abs=1e-4)
    # 90 degrees is not a symmetry of a 0.16 x 0.12 box
    assert orientation_error_deg(box, quat_multiply(quat_from_yaw(math.pi / 2), q), q) == pytest.approx(90.0, abs=1e-3)
    assert orientation_error_deg(box, quat_from_yaw(0.3 + math.radians(7)), q) == pytest.approx(7.0, abs=1e-3)


def test_plan_check_names_unknown_objects_and_primitives() -> None:
    with pytest.raises(ValidationError, match="primitive"):
        PlanSkeleton.model_validate({"steps": [{"primitive": "teleport", "object": "box"}]})
    plan = PlanSkeleton.model_validate(
        {"steps": [{"primitive": "push", "object": "crate", "params": {"place": "target"}}]}
    )
    with pytest.raises(InvalidPlanError, match="unknown object 'crate'"):
        check_plan(plan, ["box"])
    check_plan(PlanSkeleton.model_validate({"steps": [{"primitive": "release"}]}), ["box"])


def test_task_create_accepts_both_scene_forms_and_rejects_unknown_fields() -> None:
    a = TaskCreate.model_validate({"instruction": "go", "scene": {"benchmark": "box", "seed": 0}})
    assert a.options.max_replans == 3
    b = TaskCreate.model_validate({"instruction": "go", "scene": {"spec": _box_spec()}})
    assert b.scene.spec.objects[0].name == "box"  # type: ignore[union-attr]
    with pytest.raises(ValidationError):
        TaskCreate.model_validate({"instruction": "go", "scene": {"benchmark": "box"}, "colour": 1})


def test_error_codes_are_a_closed_set() -> None:
    assert {
        "ik_failure",
        "collision",
        "out_of_reach",
        "no_grasp_found",
        "slipped",
        "push_stalled",
        "object_fell",
        "timeout",
    } <= {c.value for c in ErrorCode}
