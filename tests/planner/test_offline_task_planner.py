"""The offline task planner: simplest plan first, then strategies picked by the replanning rules from the feedback."""

from __future__ import annotations

import pytest
from planner_factories import box_description, card_task, failed, observation, plan_request

from adaptpnp.contracts import (
    AttemptRecord,
    ErrorCode,
    ErrorInfo,
    PlanSkeleton,
    PlanStep,
    Primitive,
    ReflectRequest,
    check_plan,
)
from services.planner.base import PlannerError
from services.planner.offline.backend import OfflineBackend
from services.planner.offline.replanning import REPLAN_RULES
from services.planner.offline.strategies import STRATEGIES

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
    # the tool skill grasps the tool itself: a separate grasp(hook) would leave it hanging in the twin's world
    assert labels(tool) == ["push(box, place=target, tool=hook)", "release()"]
    assert "could serve as a tool" in tool.reasoning


def test_a_target_beyond_reach_with_a_tool_in_view_uses_the_tool_at_once() -> None:
    d = box_description(hook=True)
    first = backend.plan(plan_request(description=d)).plan
    for step in (0, 1):  # the grasp (the object is beyond reach) or the carry (the target is)
        replan = backend.plan(plan_request([failed(first, step, ErrorCode.out_of_reach)], d)).plan
        assert labels(replan) == ["push(box, place=target, tool=hook)", "release()"]
    # without a tool the push comes first, as before
    assert labels(backend.plan(plan_request([failed(first, 0, ErrorCode.out_of_reach)])).plan) == [
        "push(box, place=target)"
    ]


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


# ---------------------------------------------------------------------- resting on another face than the target's


def on_its_side(size: tuple[float, float, float]):  # type: ignore[no-untyped-def]
    """The box scene with the object resting on another face (not upright) and of another size; target lying."""
    d = box_description()
    bodies = [
        b.model_copy(update={"size_m": size, "upright": False, "position": (0.45, 0.10, size[0] / 2)})
        if b.name == "box"
        else b
        for b in d.bodies
    ]
    return d.model_copy(update={"bodies": bodies})


def test_a_box_on_another_face_too_wide_on_the_target_face_is_tipped_then_pushed() -> None:
    d = on_its_side((0.18, 0.12, 0.09))  # standing on end; lying (the target's face) it is 12 cm across
    first = backend.plan(plan_request(description=d)).plan
    replan = backend.plan(plan_request([failed(first, 0, ErrorCode.no_grasp_found)], d)).plan
    assert labels(replan) == ["rotate(box, place=target)", "push(box, place=target)"]
    assert "tip it about a support edge onto the face the target rests on" in replan.reasoning


def test_an_object_that_fits_the_gripper_on_the_target_face_is_tipped_then_carried() -> None:
    d = on_its_side((0.16, 0.058, 0.22))  # a book standing in a row: on the target's face 5.8 cm across
    first = backend.plan(plan_request(description=d)).plan
    replan = backend.plan(plan_request([failed(first, 0, ErrorCode.no_grasp_found)], d)).plan
    assert labels(replan) == ["rotate(box, place=target)", "grasp(box)", "moveto(box, place=target)", "release()"]
    reflection = backend.reflect(
        ReflectRequest(
            instruction="Move the box to the target pose.",
            plan=first,
            failed_step=0,
            error=ErrorInfo(code=ErrorCode.no_grasp_found, message="blocked by neighbours"),
            observation=observation(d),
        )
    ).reflection
    assert "tip it about a support edge onto the target's face first" in reflection.advice
    assert "0.058 m across" in reflection.advice and "grasp it and carry it" in reflection.advice


def test_a_tool_that_slipped_is_grasped_afresh_and_used_again() -> None:
    d = box_description(hook=True)
    first = backend.plan(plan_request(description=d)).plan
    history = [failed(first, 0, ErrorCode.out_of_reach)]
    tool = backend.plan(plan_request(history, d)).plan
    history.append(failed(tool, 0, ErrorCode.slipped, attempt=1, message="the tool 'hook' slipped in the hand"))
    again = backend.plan(plan_request(history, d)).plan
    assert labels(again) == ["push(box, place=target, tool=hook, approach=alternate)", "release()"]
    reflection = backend.reflect(
        ReflectRequest(
            instruction="Move the box to the target pose.",
            plan=tool,
            failed_step=0,
            error=ErrorInfo(code=ErrorCode.slipped, message="the tool 'hook' slipped in the hand"),
            observation=observation(d),
        )
    ).reflection
    assert "'hook' shifted in the hand" in reflection.cause and "afresh" in reflection.advice


# ---------------------------------------------------------------------- flat cards: a fixture or the table edge first


def rename_fixtures(d, names: dict[str, str]):  # type: ignore[no-untyped-def]
    bodies = [b.model_copy(update={"name": names.get(b.name, b.name)}) for b in d.bodies]
    return d.model_copy(update={"bodies": bodies, "text": ""})


def fixture_plan(place: str) -> list[str]:
    return [f"push(card, place={place})", "grasp(card)", "moveto(card, place=target)", "release()"]


@pytest.mark.parametrize(
    ("task", "place"), [("edge", "nearest table edge"), ("wall", "wall"), ("slope", "ramp"), ("slot", "slot")]
)
@pytest.mark.parametrize("seed", [0, 7])
def test_a_flat_card_that_found_no_grasp_is_pushed_against_a_fixture_or_the_edge_then_grasped(
    task: str, place: str, seed: int
) -> None:
    d = card_task(task, seed)
    first = backend.plan(plan_request(description=d)).plan
    assert labels(first) == ["grasp(card)", "moveto(card, place=target)", "release()"]  # simplest first
    history = [failed(first, 0, ErrorCode.no_grasp_found, message="no antipodal grasp on the flat card")]
    replan = backend.plan(plan_request(history, d)).plan
    assert labels(replan) == fixture_plan(place)
    check_plan(replan, ["card"])
    # the target's pad is where the card goes, never what it is pushed against; a push cannot lift it onto the pad
    assert "the target rests on the fixture 'pad'" in replan.reasoning
    assert "push(card, place=pad)" not in labels(replan)


def test_the_fixture_is_chosen_by_what_the_scene_describes_not_by_its_name() -> None:
    d = rename_fixtures(card_task("wall"), {"wall": "barrier", "chamfer": "lip", "pad": "coaster"})
    first = backend.plan(plan_request(description=d)).plan
    replan = backend.plan(plan_request([failed(first, 0, ErrorCode.no_grasp_found)], d)).plan
    # the wall and its chamfer touch: one group, named by its standing member
    assert labels(replan) == fixture_plan("barrier")
    # with the slot's floor and backstop renamed, the backstop (upright, joined to the tilted floor) is named
    d = rename_fixtures(card_task("slot"), {"slot": "b", "slot_floor": "a"})
    replan = backend.plan(plan_request([failed(first, 0, ErrorCode.no_grasp_found)], d)).plan
    assert labels(replan) == fixture_plan("b")


def test_without_a_fixture_near_the_card_it_goes_over_the_table_edge() -> None:
    d = card_task("wall")
    d = d.model_copy(update={"bodies": [b for b in d.bodies if b.name not in ("wall", "chamfer")]})
    first = backend.plan(plan_request(description=d)).plan
    replan = backend.plan(plan_request([failed(first, 0, ErrorCode.no_grasp_found)], d)).plan
    assert labels(replan) == fixture_plan("nearest table edge")


def test_a_card_target_flat_on_the_table_is_still_a_single_push() -> None:
    d = card_task("wall")
    tp = d.target_pose
    flat = tp.model_copy(update={"position": (tp.position[0], tp.position[1], 0.0065)})  # resting on the table
    d = d.model_copy(update={"target_pose": flat, "bodies": [b for b in d.bodies if b.name != "pad"]})
    first = backend.plan(plan_request(description=d)).plan
    replan = backend.plan(plan_request([failed(first, 0, ErrorCode.no_grasp_found)], d)).plan
    assert labels(replan) == ["push(card, place=target)"]


def test_a_stalled_fixture_push_is_tried_once_more_then_the_table_edge_is_next() -> None:
    d = card_task("slope")
    first = backend.plan(plan_request(description=d)).plan
    history = [failed(first, 0, ErrorCode.no_grasp_found)]
    fixture = backend.plan(plan_request(history, d)).plan
    history.append(failed(fixture, 0, ErrorCode.push_stalled, attempt=1))
    retry = backend.plan(plan_request(history, d)).plan
    assert labels(retry) == [
        "push(card, place=ramp, contact=alternate)",
        "grasp(card)",
        "moveto(card, place=target)",
        "release()",
    ]
    history.append(failed(retry, 0, ErrorCode.push_stalled, attempt=2))
    assert labels(backend.plan(plan_request(history, d)).plan) == fixture_plan("nearest table edge")


def test_a_plan_that_ran_to_its_end_and_missed_is_run_once_more() -> None:
    d = card_task("slope")
    first = backend.plan(plan_request(description=d)).plan
    history = [failed(first, 0, ErrorCode.no_grasp_found)]
    fixture = backend.plan(plan_request(history, d)).plan
    history.append(failed(fixture, 3, ErrorCode.target_not_met, attempt=1, message="card is 11.9 cm off"))
    again = backend.plan(plan_request(history, d)).plan  # the card lies off the pad, flat on the table
    assert labels(again) == fixture_plan("ramp")
    assert "ran every step but missed the target" in again.reasoning
    history.append(failed(again, 3, ErrorCode.target_not_met, attempt=2))
    assert labels(backend.plan(plan_request(history, d)).plan) != fixture_plan("ramp")  # not a third time


def test_a_card_already_on_the_target_pad_may_be_pushed_into_place() -> None:
    d = card_task("wall")
    tp = d.target_pose
    on_pad = [
        b.model_copy(update={"position": (tp.position[0] + 0.04, tp.position[1], tp.position[2])})
        if b.name == "card"
        else b
        for b in d.bodies
    ]
    d = d.model_copy(update={"bodies": on_pad})
    fixture = PlanSkeleton(steps=[PlanStep(primitive=Primitive.push, object="card", params={"place": "wall"})])
    history = [AttemptRecord(attempt=0, plan=fixture)]  # every step ran, the target was missed
    assert labels(backend.plan(plan_request(history, d)).plan) == ["push(card, place=target, contact=alternate)"]
    # as the gateway reports it: the last step failed with target_not_met; on the pad a push refines it
    history = [failed(fixture, 0, ErrorCode.target_not_met)]
    assert labels(backend.plan(plan_request(history, d)).plan) == ["push(card, place=target, contact=alternate)"]


def test_a_card_turned_over_on_the_target_pad_is_still_at_the_targets_level() -> None:
    """A carry may set the card down turned over (z axis down: the description says not upright); at the target's
    height it still lies on the target's pair of faces, so a push refines it instead of a carry from the table edge."""
    d = card_task("edge")
    tp = d.target_pose
    on_pad = [
        b.model_copy(update={"position": (tp.position[0] + 0.01, tp.position[1], tp.position[2]), "upright": False})
        if b.name == "card"
        else b
        for b in d.bodies
    ]
    d = d.model_copy(update={"bodies": on_pad})
    carry = PlanSkeleton(
        steps=[
            PlanStep(primitive=Primitive.push, object="card", params={"place": "nearest table edge"}),
            PlanStep(primitive=Primitive.grasp, object="card"),
            PlanStep(primitive=Primitive.moveto, object="card", params={"place": "target"}),
            PlanStep(primitive=Primitive.release),
        ]
    )
    history = [failed(carry, 3, ErrorCode.target_not_met)]
    assert labels(backend.plan(plan_request(history, d)).plan) == ["push(card, place=target, contact=alternate)"]
    # a card standing on its edge at the pad (not upright, its centre 4 cm up) is not at the target's level
    standing = [
        b.model_copy(update={"position": (tp.position[0], tp.position[1], tp.position[2] + 0.0325), "upright": False})
        if b.name == "card"
        else b
        for b in d.bodies
    ]
    d2 = d.model_copy(update={"bodies": standing})
    assert labels(backend.plan(plan_request(history, d2)).plan) != ["push(card, place=target, contact=alternate)"]
