"""The offline backend: simplest plan first, learning from execution feedback, reflection and selection."""

from __future__ import annotations

import math

import pytest
from planner_factories import (
    APERTURE,
    TARGET_POSITION,
    TARGET_YAW,
    box_description,
    failed,
    observation,
    plan_request,
    png_image,
)

from adaptpnp.contracts import (
    AttemptRecord,
    CandidateView,
    ErrorCode,
    ErrorInfo,
    PlanSkeleton,
    PlanStep,
    Pose,
    Primitive,
    ReflectRequest,
    SelectRequest,
    check_plan,
)
from adaptpnp.geometry import quat_from_yaw
from services.planner.backends.base import PlannerError
from services.planner.backends.offline import REPLAN_RULES, STRATEGIES, OfflineBackend

backend = OfflineBackend()


def labels(plan: PlanSkeleton) -> list[str]:
    return [s.label() for s in plan.steps]


def test_first_plan_is_direct_pick_and_place() -> None:
    answer = backend.plan(plan_request())
    assert labels(answer.plan) == ["grasp(box)", "moveto(box, place=target)", "release()"]
    assert answer.backend == "offline"
    check_plan(answer.plan, ["box"])


def test_plans_are_deterministic() -> None:
    first = backend.plan(plan_request()).model_dump_json()
    assert all(OfflineBackend().plan(plan_request()).model_dump_json() == first for _ in range(3))


def test_reasoning_reads_like_chain_of_thought() -> None:
    text = backend.plan(plan_request()).plan.reasoning
    order = [text.index(k) for k in ("Object identities", "Spatial relations", "Environment features", "Plan:")]
    assert order == sorted(order)
    assert "'box' (object, box 0.120 x 0.160 x 0.060 m)" in text
    assert "gripper opens to 0.080 m" in text
    assert "the target rests on the table surface" in text


def test_no_grasp_found_on_a_table_target_gives_a_single_push() -> None:
    first = backend.plan(plan_request()).plan
    history = [failed(first, 0, ErrorCode.no_grasp_found, message="no antipodal grasp: object wider than 0.08 m")]
    replan = backend.plan(plan_request(history)).plan
    assert labels(replan) == ["push(box, place=target)"]
    assert "no_grasp_found" in replan.reasoning
    assert "wider than 0.08 m" in replan.reasoning  # the feedback is recorded in the chain of thought


def test_no_grasp_found_with_a_target_off_the_table_pushes_to_the_edge_first() -> None:
    d = box_description(target_z=0.35)  # e.g. on a shelf: a push cannot get there
    first = backend.plan(plan_request(description=d)).plan
    replan = backend.plan(plan_request([failed(first, 0, ErrorCode.no_grasp_found)], d)).plan
    assert labels(replan) == [
        "push(box, place=nearest table edge)",
        "grasp(box)",
        "moveto(box, place=target)",
        "release()",
    ]


def test_never_repeats_a_plan_that_failed_the_same_way() -> None:
    first = backend.plan(plan_request()).plan
    history = [failed(first, 0, ErrorCode.no_grasp_found)]
    push = backend.plan(plan_request(history)).plan
    history.append(failed(push, 0, ErrorCode.push_stalled, attempt=1))
    retry = backend.plan(plan_request(history)).plan
    assert labels(retry) == ["push(box, place=target, contact=alternate)"]
    history.append(failed(retry, 0, ErrorCode.push_stalled, attempt=2))
    third = backend.plan(plan_request(history)).plan
    tried = {tuple(labels(a.plan)) for a in history}
    assert tuple(labels(third)) not in tried
    # grasping the box where it lies found no grasp: no later plan grasps it first
    assert third.steps[0].primitive is not Primitive.grasp
    assert labels(third) == [
        "push(box, place=nearest table edge)",
        "grasp(box)",
        "moveto(box, place=target)",
        "release()",
    ]


def test_out_of_reach_pushes_toward_the_target_first() -> None:
    first = backend.plan(plan_request()).plan
    replan = backend.plan(plan_request([failed(first, 1, ErrorCode.out_of_reach)])).plan
    assert labels(replan) == ["push(box, place=target)"]
    # the push cannot reach either: an elongated object in the scene becomes a tool
    d = box_description(hook=True)
    history = [failed(first, 1, ErrorCode.out_of_reach), failed(replan, 0, ErrorCode.out_of_reach, attempt=1)]
    tool = backend.plan(plan_request(history, d)).plan
    assert labels(tool) == ["grasp(hook)", "push(box, place=target, tool=hook)", "release()"]
    assert "could serve as a tool" in tool.reasoning


@pytest.mark.parametrize("code", [c for c in ErrorCode])
def test_every_error_code_gets_a_valid_new_plan(code: ErrorCode) -> None:
    first = backend.plan(plan_request()).plan
    replan = backend.plan(plan_request([failed(first, 0, code)])).plan
    check_plan(replan, ["box"])
    assert labels(replan) != labels(first)


def test_an_unmet_goal_without_error_refines_with_a_push() -> None:
    push = PlanSkeleton(steps=[PlanStep(primitive=Primitive.push, object="box", params={"place": "target"})])
    history = [AttemptRecord(attempt=0, plan=push)]
    assert labels(backend.plan(plan_request(history)).plan) == ["push(box, place=target, contact=alternate)"]


def test_rule_table_names_only_known_strategies() -> None:
    assert all(name in STRATEGIES for names in REPLAN_RULES.values() for name in names)


def test_runs_out_of_plans_with_a_clear_error() -> None:
    d = box_description()
    history = []
    for attempt in range(16):
        try:
            plan = backend.plan(plan_request(history, d)).plan
        except PlannerError as exc:
            assert exc.code is ErrorCode.planner_error
            assert "no untried plan left" in exc.message
            break
        history.append(failed(plan, 0, ErrorCode.no_grasp_found, attempt=attempt))
    else:
        pytest.fail("the offline planner kept proposing plans that already failed the same way")
    sigs = [tuple(labels(a.plan)) for a in history]
    assert len(sigs) == len(set(sigs))


def test_unknown_target_object_is_a_request_error() -> None:
    d = box_description().model_copy(update={"target_object": "mug"})
    with pytest.raises(PlannerError) as info:
        backend.plan(plan_request(description=d))
    assert info.value.code is ErrorCode.invalid_request and "'mug'" in info.value.message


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


def candidates() -> list[CandidateView]:
    tx, ty, tz = TARGET_POSITION
    return [
        CandidateView(
            index=0, pose=Pose(position=(tx + 0.06, ty, tz), orientation=quat_from_yaw(TARGET_YAW)), image=png_image()
        ),
        # right place, but 180 deg off: the same box footprint, so the yaw error is zero (symmetry-blind)
        CandidateView(
            index=1, pose=Pose(position=(tx + 0.01, ty, tz), orientation=quat_from_yaw(TARGET_YAW + math.pi))
        ),
        CandidateView(
            index=2, pose=Pose(position=(tx, ty, tz), orientation=quat_from_yaw(TARGET_YAW + math.radians(40)))
        ),
        CandidateView(index=3, pose=Pose(position=(0.3, 0.3, tz))),
    ]


def select(step: PlanStep, cands: list[CandidateView] | None = None, region: bool = False):  # type: ignore[no-untyped-def]
    return backend.select(
        SelectRequest(
            instruction="Move the box to the target pose.",
            step=step,
            candidates=cands or candidates(),
            description=box_description(region=region),
        )
    )


def test_selection_picks_the_candidate_nearest_the_target_pose() -> None:
    answer = select(PlanStep(primitive=Primitive.push, object="box", params={"place": "target"}))
    # 1 cm and 0 deg (symmetric) beats 0 cm and 40 deg (40 deg ~ 12 cm at 3 cm per 10 deg) and 6 cm
    assert answer.index == 1
    assert "candidate 1" in answer.reasoning


def test_selection_without_a_target_place_takes_the_best_ranked() -> None:
    step = PlanStep(primitive=Primitive.push, object="box", params={"place": "nearest table edge"})
    assert select(step).index == 0
    shuffled = list(reversed(candidates()))
    assert select(step, shuffled).index == 0


def test_selection_for_a_region_target_takes_the_nearest_to_its_centre() -> None:
    answer = select(PlanStep(primitive=Primitive.moveto, object="box", params={"place": "target"}), region=True)
    assert answer.index == 2


def test_selection_returns_a_number_that_was_offered() -> None:
    cands = [c.model_copy(update={"index": c.index + 5}) for c in candidates()]
    for place in ("target", "nearest table edge"):
        answer = select(PlanStep(primitive=Primitive.push, object="box", params={"place": place}), cands)
        assert answer.index in {c.index for c in cands}


def test_selection_rejects_repeated_candidate_numbers() -> None:
    cands = [c.model_copy(update={"index": 0}) for c in candidates()]
    with pytest.raises(PlannerError) as info:
        select(PlanStep(primitive=Primitive.push, object="box", params={"place": "target"}), cands)
    assert info.value.code is ErrorCode.invalid_request
