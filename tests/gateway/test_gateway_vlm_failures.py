"""How the loop treats a VLM planner's failures: invalid answers spend a replan, the last attempt is not reflected.

Scripted downstream clients (``gateway_fakes``); the planner raises what the real ``openai`` backend raises.
"""

from __future__ import annotations

from gateway_fakes import ScriptedPlannerClient, kinds

from adaptpnp.contracts import ErrorCode, ErrorInfo, PlanRequest, PlanResponse, ReflectRequest, ReflectResponse, Status
from services.common.clients import ServiceCallError

INVALID = ErrorInfo(code=ErrorCode.invalid_answer, message="model 'm' gave an invalid plan twice; first: ...")


class FailingFirst(ScriptedPlannerClient):
    """Plan and/or reflect calls fail with the given errors (one per call, then they answer)."""

    def __init__(self, plan_errors: list[ErrorInfo] = (), reflect_errors: list[ErrorInfo] = ()) -> None:  # type: ignore[assignment]
        super().__init__()
        self.plan_errors = list(plan_errors)
        self.reflect_errors = list(reflect_errors)

    def plan(self, request: PlanRequest) -> PlanResponse:
        if self.plan_errors:
            self.plan_requests.append(request)
            raise ServiceCallError(502, self.plan_errors.pop(0), service="planner")
        return super().plan(request)

    def reflect(self, request: ReflectRequest) -> ReflectResponse:
        if self.reflect_errors:
            self.reflect_requests.append(request)
            raise ServiceCallError(502, self.reflect_errors.pop(0), service="planner")
        return super().reflect(request)


def test_an_invalid_plan_answer_spends_a_replan_and_the_next_plan_hears_why(harness_factory) -> None:
    planner = FailingFirst(plan_errors=[INVALID])
    h = harness_factory(planner=planner)
    task_id = h.run(max_replans=3)
    task = h.store.require_task(task_id)
    assert task.status is Status.succeeded and task.result.replans == 1
    assert [k[:2] for k in kinds(h, task_id)][:3] == [("plan", 0), ("reflect", 0), ("plan", 1)]
    assert planner.reflect_requests == []  # nothing ran: no reflection call
    record = planner.plan_requests[1].history[0]
    assert record.error == INVALID and record.failed_step is None and record.reflection is None


def test_the_last_attempt_is_not_reflected_and_the_real_errors_stay(harness_factory) -> None:
    h = harness_factory(outcomes=[ErrorCode.push_stalled] * 10)
    task_id = h.run(max_replans=2)
    task = h.store.require_task(task_id)
    assert task.status is Status.failed and task.error.code is ErrorCode.push_stalled
    assert len(h.planner.reflect_requests) == 2  # attempts 0 and 1; none after the last
    last = [j for j in h.store.list_jobs(task_id) if j.kind.value == "reflect"][-1]
    assert last.summary["reflection_skipped"] == "no replan follows"
    assert all(f"attempt {a}: push_stalled" in task.result.message for a in range(3))


def test_an_invalid_reflection_does_not_end_the_task(harness_factory) -> None:
    bad = ErrorInfo(code=ErrorCode.invalid_answer, message="model 'm' gave an invalid reflection twice")
    planner = FailingFirst(reflect_errors=[bad])
    h = harness_factory(planner=planner, outcomes=[ErrorCode.push_stalled])
    task_id = h.run(max_replans=3)
    task = h.store.require_task(task_id)
    assert task.status is Status.succeeded and task.result.replans == 1
    record = planner.plan_requests[1].history[0]
    assert record.error.code is ErrorCode.push_stalled and record.reflection is None


def test_a_reflector_outage_still_ends_the_task_as_infrastructure(harness_factory) -> None:
    down = ErrorInfo(code=ErrorCode.service_unavailable, message="VLM endpoint failed 3 time(s)")
    h = harness_factory(planner=FailingFirst(reflect_errors=[down]), outcomes=[ErrorCode.push_stalled])
    task_id = h.run(max_replans=3)
    task = h.store.require_task(task_id)
    assert task.status is Status.failed and task.error == down
