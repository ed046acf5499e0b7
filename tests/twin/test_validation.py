"""Request validation (services/twin/validation.py): a bad request fails clearly, before any candidate."""

from __future__ import annotations

import pytest
from twin_factories import push_request

from adaptpnp.contracts import ErrorCode, PlanStep, Pose
from services.twin.pipeline import evaluate_chunk, sample
from services.twin.types import TwinError


@pytest.mark.parametrize(
    ("overrides", "needle"),
    [
        ({"step": PlanStep(primitive="push", object="ghost")}, "unknown object 'ghost'"),
        ({"step": PlanStep(primitive="push")}, "names no object"),
        ({"anchor": (2.0, 0.0, 0.0)}, "not above the support surface"),
        ({"anchor": (0.5, 0.0, -0.3)}, "below the table top"),
        ({"anchor": (0.5, 0.0, 1.5)}, "no support surface near the point"),
        ({"object_poses": {"wall": Pose(position=(0.5, 0.0, 0.03))}}, "not movable objects"),
        ({"step": PlanStep(primitive="release")}, "samples no sub-goals for primitive 'release'"),
        ({"step": PlanStep(primitive="grasp", object="box")}, "samples no sub-goals for primitive 'grasp'"),
    ],
)
def test_bad_requests_fail_clearly(overrides: dict, needle: str) -> None:
    req = push_request(**overrides)
    with pytest.raises(TwinError) as err:
        sample(req)
    assert err.value.code is ErrorCode.invalid_request
    assert err.value.status == 422
    assert needle in err.value.message
    with pytest.raises(TwinError):
        evaluate_chunk(req, [0])
