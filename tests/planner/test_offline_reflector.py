"""The offline reflector: causes that name the measurements, advice that names the alternative."""

from __future__ import annotations

import pytest
from planner_factories import APERTURE, box_description, card_task, observation, plan_request

from adaptpnp.contracts import ErrorCode, ErrorInfo, ReflectRequest
from services.planner.base import PlannerError
from services.planner.offline.backend import OfflineBackend

backend = OfflineBackend()


def reflect(code: ErrorCode, step: int = 0, message: str = "skill failed"):  # type: ignore[no-untyped-def]
    plan = backend.plan(plan_request()).plan
    return backend.reflect(
        ReflectRequest(
            instruction="Move the box to the target pose.",
            plan=plan,
            failed_step=step,
            error=ErrorInfo(code=code, message=message),
            observation=observation(),
        )
    ).reflection


def test_reflection_compares_width_to_gripper_aperture() -> None:
    r = reflect(ErrorCode.no_grasp_found, message="no grasp pose found")
    assert "0.120 m across" in r.cause and f"{APERTURE:.3f} m opening" in r.cause
    assert "grasp(box)" in r.cause and "no grasp pose found" in r.cause
    assert "push" in r.advice.lower() and "target" in r.advice


def test_reflection_for_a_thin_object_says_it_lies_flat() -> None:
    d = box_description()
    card = d.bodies[1].model_copy(update={"size_m": (0.05, 0.09, 0.005)})
    d = d.model_copy(
        update={
            "bodies": [d.bodies[0], card],
            "target_pose": d.target_pose.model_copy(update={"position": (0.6, 0.0, 0.5)}),
        }
    )
    plan = backend.plan(plan_request(description=d)).plan
    r = backend.reflect(
        ReflectRequest(
            instruction="Put the card on the shelf.",
            plan=plan,
            failed_step=0,
            error=ErrorInfo(code=ErrorCode.no_grasp_found, message="none"),
            observation=observation(d),
        )
    ).reflection
    assert "0.005 m thick" in r.cause
    assert "nearest table edge" in r.advice


@pytest.mark.parametrize("code", [c for c in ErrorCode])
def test_every_error_code_has_a_cause_and_advice(code: ErrorCode) -> None:
    r = reflect(code, step=1)
    assert code.value in r.cause and "moveto(box, place=target)" in r.cause
    assert len(r.advice) > 20


def test_reflect_rejects_a_failed_step_past_the_plan() -> None:
    with pytest.raises(PlannerError) as info:
        reflect(ErrorCode.collision, step=7)
    assert info.value.code is ErrorCode.invalid_request


def test_reflection_on_a_flat_card_names_the_fixture_and_the_raised_target() -> None:
    d = card_task("wall")
    first = backend.plan(plan_request(description=d)).plan
    r = backend.reflect(
        ReflectRequest(
            instruction="Pick up the card.",
            plan=first,
            failed_step=0,
            error=ErrorInfo(code=ErrorCode.no_grasp_found, message="no grasp"),
            observation=observation(d),
        )
    ).reflection
    assert "thick and lies flat" in r.cause
    assert "The target rests on 'pad', 0.020 m above the table" in r.advice
    assert "push it against the fixture 'wall' (with 'chamfer')" in r.advice
