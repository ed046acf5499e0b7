"""The runner over a full executor (429: deferred, not failed) and an executor that lost the episode (recreated)."""

from __future__ import annotations

from gateway_fakes import ScriptedExecutorClient, make_scene

from adaptpnp.contracts import EpisodeCreate, EpisodeInfo, ErrorCode, ErrorInfo, Status
from services.common.clients import ServiceCallError
from services.gateway.jobs.recovery import DeferPolicy


class FullThenFreeExecutor(ScriptedExecutorClient):
    """Answers 429 (every slot held) to the first ``full`` creates."""

    def __init__(self, full: int) -> None:
        super().__init__(make_scene())
        self.full = full

    def create_episode(self, request: EpisodeCreate) -> EpisodeInfo:
        if self.full > 0:
            self.full -= 1
            raise ServiceCallError(
                429, ErrorInfo(code=ErrorCode.service_unavailable, message="all 8 episode slots"), service="executor"
            )
        return super().create_episode(request)


class ForgetfulExecutor(ScriptedExecutorClient):
    """Loses the episode (as a restarted executor does) just before the first step."""

    def __init__(self) -> None:
        super().__init__(make_scene())
        self.lost_once = False

    def step(self, episode_id, request):  # type: ignore[no-untyped-def]
        if not self.lost_once:
            self.lost_once = True
            message = f"no episode {episode_id!r}: it was never created, was deleted, or was evicted"
            raise ServiceCallError(404, ErrorInfo(code=ErrorCode.invalid_request, message=message), service="executor")
        return super().step(episode_id, request)


def test_a_full_executor_defers_the_job_and_the_task_still_succeeds(harness_factory) -> None:  # type: ignore[no-untyped-def]
    executor = FullThenFreeExecutor(full=2)
    h = harness_factory(executor=executor)
    h.runner.defer = DeferPolicy(max_wait_s=60, base_s=0.01, cap_s=0.02)
    task_id = h.run()
    task = h.store.require_task(task_id)
    assert task.status is Status.succeeded, task.error
    plan = next(j for j in h.store.list_jobs(task_id) if j.kind.value == "plan")
    assert plan.runs == 3 and plan.summary["deferrals"] == 2
    events = [e.type for e in h.store.read_events(task_id)]
    assert events.count("job.deferred") == 2


def test_without_a_defer_policy_a_full_executor_fails_the_task_clearly(harness_factory) -> None:  # type: ignore[no-untyped-def]
    h = harness_factory(executor=FullThenFreeExecutor(full=1))
    task = h.store.require_task(h.run())
    assert task.status is Status.failed and task.error is not None
    assert task.error.code is ErrorCode.service_unavailable


def test_an_episode_the_executor_lost_is_recreated_and_the_step_runs(harness_factory) -> None:  # type: ignore[no-untyped-def]
    executor = ForgetfulExecutor()
    h = harness_factory(executor=executor)
    task_id = h.run()
    assert h.store.require_task(task_id).status is Status.succeeded
    assert len(executor.episodes) == 2, "created once by the plan job, once more after the loss"
    messages = [e.data.get("message", "") for e in h.store.read_events(task_id) if e.type == "task.progress"]
    assert any("recreated" in m for m in messages)
