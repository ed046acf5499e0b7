"""The task's planning budget: planner time recorded per job, a task that spends its budget fails ``timeout``."""

from __future__ import annotations

from gateway_fakes import ScriptedPlannerClient, kinds

from adaptpnp.contracts import ErrorCode, Status


class SlowPlanner(ScriptedPlannerClient):
    """A scripted planner whose every answer takes ``seconds`` on a fake clock the runner reads."""

    def __init__(self, seconds: float, **kwargs) -> None:
        super().__init__(**kwargs)
        self.seconds = seconds
        self.now = 0.0
        self.calls: list[str] = []

    def clock(self) -> float:
        return self.now

    def _took(self, what: str) -> None:
        self.calls.append(what)
        self.now += self.seconds

    def plan(self, request):
        self._took("plan")
        return super().plan(request)

    def reflect(self, request):
        self._took("reflect")
        return super().reflect(request)

    def select(self, request):
        self._took("select")
        return super().select(request)


def budgeted(harness_factory, seconds: float, budget: float, **kwargs):
    planner = SlowPlanner(seconds)
    h = harness_factory(planner=planner, settings={"planning_budget_s": budget}, **kwargs)
    assert h.runner.planning_budget_s == budget  # the setting reaches the runner
    h.runner.clock = planner.clock
    return h, planner


def test_planner_time_is_recorded_per_job_and_a_task_within_its_budget_succeeds(harness_factory) -> None:
    h, _ = budgeted(harness_factory, seconds=40.0, budget=100.0)
    task_id = h.run()
    assert h.store.require_task(task_id).status is Status.succeeded
    jobs = h.store.list_jobs(task_id)
    assert [j.summary.get("planning_s") for j in jobs] == [40.0, None, 40.0, None]  # plan, sample, select, execute
    assert h.runner.planning_spent(task_id) == (80.0, 2)


def test_a_task_whose_planner_calls_exceed_the_planning_budget_fails_with_a_clear_error(harness_factory) -> None:
    # the push fails, so a reflection and a replan follow: 40 s each; the budget runs out at the reflection
    h, planner = budgeted(harness_factory, seconds=40.0, budget=100.0, outcomes=[ErrorCode.push_stalled])
    task_id = h.run()
    task = h.store.require_task(task_id)
    assert task.status is Status.failed and not task.result.success
    assert task.error.code is ErrorCode.timeout
    assert "planning budget of 100 s (GATEWAY_PLANNING_BUDGET_S) is spent" in task.error.message
    assert (
        "120.0 s" in task.error.message and "reflect answer of attempt 0 arrived after it ran out" in task.error.message
    )
    assert task.error.message in task.result.message
    assert planner.calls == ["plan", "select", "reflect"]  # no replan was asked for
    assert kinds(h, task_id)[-1] == ("reflect", 0, None, "failed")
    assert h.store.read_events(task_id)[-1].type == "task.failed"
    # the same failing push with room in the budget replans as usual
    h2, planner2 = budgeted(harness_factory, seconds=40.0, budget=1000.0, outcomes=[ErrorCode.push_stalled])
    assert h2.store.require_task(h2.run()).status is Status.succeeded
    assert planner2.calls == ["plan", "select", "reflect", "plan", "select"]


def test_a_budget_spent_before_a_call_fails_the_task_without_calling_the_planner(harness_factory) -> None:
    h, planner = budgeted(harness_factory, seconds=40.0, budget=100.0)
    task_id = h.submit()
    h.runner.run(h.queue.pop())  # plan: 40 s
    planner.now += 60.0  # time passes outside the planner: it does not count
    h.runner.run(h.queue.pop())  # sample: no planner call
    h.runner.planning_budget_s = 40.0  # now spent exactly
    h.runner.run(h.queue.pop())  # select
    task = h.store.require_task(task_id)
    assert task.status is Status.failed and task.error.code is ErrorCode.timeout
    assert "spent before the select call of attempt 0" in task.error.message
    assert planner.calls == ["plan"]
