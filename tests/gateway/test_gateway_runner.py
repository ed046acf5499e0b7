"""The job runner's control flow, with scripted downstream clients (see ``gateway_fakes``).

These test what the gateway decides: which jobs follow which, replans, the replan limit,
deterministic successor ids, redelivery safety. The real services run in the integration tests.
"""

from __future__ import annotations

import math
from pathlib import Path

from gateway_fakes import PUSH_PLAN, SCRIPTED_GRASP, ScriptedPlannerClient, ScriptedTwinClient, kinds, scene_dict

from adaptpnp.contracts import ErrorCode, ErrorInfo, JobKind, PlanSkeleton, PlanStep, Pose, Status, StepRequest
from adaptpnp.geometry import quat_from_yaw
from services.gateway.jobs.chain import derive_seed, job_id_for


def test_push_task_runs_plan_sample_select_execute_and_succeeds(harness_factory) -> None:
    h = harness_factory()
    task_id = h.run()
    task = h.store.require_task(task_id)
    assert task.status is Status.succeeded
    assert task.result.success and task.result.replans == 0
    assert task.result.position_error_m < 0.03
    assert kinds(h, task_id) == [
        ("plan", 0, None, "succeeded"),
        ("sample", 0, 0, "succeeded"),
        ("select", 0, 0, "succeeded"),
        ("execute", 0, 0, "succeeded"),
    ]
    jobs = h.store.list_jobs(task_id)
    assert all(j.task_id == task_id for j in jobs)
    assert [j.parent_id for j in jobs] == [None, jobs[0].id, jobs[1].id, jobs[2].id]
    # the executor episode is the task, built from the task's scene and seed, and freed at the end
    assert [(e.episode_id, e.seed) for e in h.executor.episodes] == [(task_id, 0)]
    assert h.executor.deleted == [task_id]
    # the twin sampled around the target pose (place=target), with the derived seed
    (sample,) = h.twin.requests
    assert sample.anchor == tuple(h.scene.target.pose.position)
    assert math.isclose(sample.anchor_yaw, math.radians(30), abs_tol=1e-9)
    assert sample.seed == derive_seed(0, 0, 0)
    # the executor step's idempotency key is the execute job's id; the sub-goal is the selected candidate
    (step,) = h.executor.step_calls
    assert step.step_id == jobs[3].id
    assert step.subgoal.position == (sample.anchor[0], sample.anchor[1], h.scene.objects[0].pose.position[2])
    # images are files, summaries name them
    folder = Path(h.settings.artifact_dir) / task_id
    assert jobs[0].summary["observation"] == "attempt0-plan-observation.png"
    names = [c["image"] for c in jobs[1].summary["candidates"]]
    assert names == [f"attempt0-step0-candidate{k}.png" for k in range(4)]
    for name in [jobs[0].summary["observation"], *names]:
        assert (folder / name).read_bytes().startswith(b"\x89PNG")
    assert jobs[2].summary["index"] == 0 and jobs[0].summary["plan"] == ["push(box, place=target)"]
    # only the plan job needs images: the sample job (place=target) reads the poses from the episode's state
    assert h.executor.observations == 1 and h.executor.states == 1


def test_failed_step_is_reflected_on_and_replanned_with_history(harness_factory) -> None:
    h = harness_factory(outcomes=[ErrorCode.push_stalled])
    task_id = h.run()
    task = h.store.require_task(task_id)
    assert task.status is Status.succeeded and task.result.replans == 1 and task.attempt == 1
    assert [k[:2] for k in kinds(h, task_id)] == [
        ("plan", 0),
        ("sample", 0),
        ("select", 0),
        ("execute", 0),
        ("reflect", 0),
        ("plan", 1),
        ("sample", 1),
        ("select", 1),
        ("execute", 1),
    ]
    failed = h.store.list_jobs(task_id)[3]
    assert failed.status is Status.failed and failed.error.code is ErrorCode.push_stalled
    (reflect,) = h.planner.reflect_requests
    assert reflect.failed_step == 0 and reflect.error.code is ErrorCode.push_stalled
    first, second = h.planner.plan_requests
    assert first.history == []
    assert [r.attempt for r in second.history] == [0]
    assert second.history[0].reflection.cause == "step 0 failed with push_stalled"
    # a new attempt samples with a different seed
    assert [r.seed for r in h.twin.requests] == [derive_seed(0, 0, 0), derive_seed(0, 1, 0)]


def test_replans_stop_at_max_replans_and_the_task_fails_with_the_errors(harness_factory) -> None:
    h = harness_factory(outcomes=[ErrorCode.push_stalled] * 10)
    task_id = h.run(max_replans=2)
    task = h.store.require_task(task_id)
    assert task.status is Status.failed
    assert task.result.success is False and task.result.replans == 2
    assert task.error.code is ErrorCode.push_stalled
    for attempt in range(3):
        assert f"attempt {attempt}: push_stalled" in task.result.message
    plans = [k for k in kinds(h, task_id) if k[0] == "plan"]
    assert [p[1] for p in plans] == [0, 1, 2]
    assert [k[0] for k in kinds(h, task_id)].count("reflect") == 3
    assert len(h.planner.plan_requests) == 3
    events = h.store.read_events(task_id)
    assert events[-1].type == "task.failed"
    assert sum(e.type.startswith("task.") and e.type != "task.progress" for e in events) == 3  # queued, running, failed


def test_zero_replans_means_one_attempt(harness_factory) -> None:
    h = harness_factory(outcomes=[ErrorCode.out_of_reach])
    task_id = h.run(max_replans=0)
    assert h.store.require_task(task_id).status is Status.failed
    assert [k[0] for k in kinds(h, task_id)] == ["plan", "sample", "select", "execute", "reflect"]


def test_successor_ids_are_deterministic(harness_factory) -> None:
    h = harness_factory(outcomes=[ErrorCode.push_stalled])
    task_id = h.run()
    for job in h.store.list_jobs(task_id):
        parent = job.parent_id or task_id
        assert job.id == job_id_for(parent, job.kind, job.attempt, job.step_index)
    again = harness_factory(outcomes=[ErrorCode.push_stalled])
    other = again.run()
    assert [j.kind for j in again.store.list_jobs(other)] == [j.kind for j in h.store.list_jobs(task_id)]
    assert [r.seed for r in again.twin.requests] == [r.seed for r in h.twin.requests]


def test_redelivered_finished_jobs_create_no_duplicates_and_do_not_rerun_steps(harness_factory) -> None:
    h = harness_factory(outcomes=[ErrorCode.push_stalled])
    task_id = h.run()
    jobs_before = h.store.list_jobs(task_id)
    events_before = len(h.store.read_events(task_id))
    calls = (len(h.planner.plan_requests), len(h.twin.requests), len(h.executor.step_calls))
    for job in jobs_before:  # every message delivered a second time
        h.runner.run(job.id)
    h.queue.drain()
    assert h.store.list_jobs(task_id) == jobs_before
    assert len(h.store.read_events(task_id)) == events_before
    assert (len(h.planner.plan_requests), len(h.twin.requests), len(h.executor.step_calls)) == calls


def test_commit_without_enqueue_is_repaired_by_redelivery(harness_factory) -> None:
    """A worker dies after committing a job but before enqueueing its successor: the redelivery enqueues it."""
    h = harness_factory()
    task_id = h.submit()
    plan_id = h.queue.pop()
    h.runner.run(plan_id)
    lost = h.queue.pop()  # the successor's message is lost
    assert lost is not None and len(h.queue) == 0
    h.runner.run(plan_id)  # redelivery of the finished plan job
    assert h.queue.pending() == [lost]
    h.queue.drain()
    assert h.store.require_task(task_id).status is Status.succeeded
    assert len(h.store.list_jobs(task_id)) == 4


def test_redelivery_of_a_running_execute_job_does_not_move_the_object_twice(harness_factory) -> None:
    """The worker died during the executor call: the job runs again, the executor dedupes its step id."""
    h = harness_factory()
    task_id = h.submit()
    for _ in range(3):  # plan, sample, select
        h.runner.run(h.queue.pop())
    execute_id = h.queue.pop()
    job = h.store.get_job(execute_id)
    assert job.kind is JobKind.execute
    # the first delivery: started, the step reached the executor, then the worker was killed
    h.store.start_job(execute_id)
    subgoal = Pose.model_validate(h.store.get_output(job.parent_id)["pose"])
    h.executor.step(task_id, StepRequest(step_id=execute_id, step=PUSH_PLAN.steps[0], subgoal=subgoal))
    assert h.executor.poses["box"] == subgoal
    moved_before = dict(h.executor.poses)
    h.runner.run(execute_id)  # the redelivery
    assert h.store.get_job(execute_id).runs == 2
    assert [c.step_id for c in h.executor.step_calls] == [execute_id, execute_id]
    assert len(h.executor.executed) == 1  # one step actually executed
    assert h.executor.poses == moved_before
    assert len(h.store.list_jobs(task_id)) == 4


def test_no_feasible_subgoal_is_reflected_on(harness_factory) -> None:
    h = harness_factory(twin=ScriptedTwinClient(empty_calls={0}))
    task_id = h.run()
    jobs = h.store.list_jobs(task_id)
    assert [j.kind.value for j in jobs][:3] == ["plan", "sample", "reflect"]
    assert jobs[1].status is Status.failed and jobs[1].error.code is ErrorCode.no_feasible_subgoal
    assert "all rejected (toppled: 5)" in jobs[1].error.message
    assert h.store.require_task(task_id).status is Status.succeeded


def test_invalid_plan_is_reflected_on_and_replanned(harness_factory) -> None:
    bad = PlanSkeleton(steps=[PlanStep(primitive="push", object="ghost", params={"place": "target"})])
    h = harness_factory(planner=ScriptedPlannerClient(plans=[bad, PUSH_PLAN]))
    task_id = h.run()
    jobs = h.store.list_jobs(task_id)
    assert jobs[0].status is Status.failed and jobs[0].error.code is ErrorCode.invalid_plan
    assert "ghost" in jobs[0].error.message and "box" in jobs[0].error.message
    assert jobs[1].kind is JobKind.reflect
    assert h.store.require_task(task_id).status is Status.succeeded


def test_missed_target_is_a_failure_of_the_last_step(harness_factory) -> None:
    h = harness_factory(twin=ScriptedTwinClient(offset_m=0.1))
    task_id = h.run(max_replans=1)
    task = h.store.require_task(task_id)
    assert task.status is Status.failed
    execute = [j for j in h.store.list_jobs(task_id) if j.kind is JobKind.execute]
    assert [j.error.code for j in execute] == [ErrorCode.target_not_met] * 2
    assert "10.0 cm" in execute[0].error.message
    assert math.isclose(task.result.position_error_m, 0.1, abs_tol=1e-6)


def test_box_turned_half_a_turn_counts_as_aligned(harness_factory) -> None:
    """Symmetry-aware evaluation: the twin proposes the target yaw + 180 degrees, which a box cannot tell apart."""

    class FlippedTwin(ScriptedTwinClient):
        def sample(self, request):
            result = super().sample(request)
            for c in result.candidates:
                c.pose = c.pose.model_copy(update={"orientation": quat_from_yaw(math.radians(30 + 180))})
            return result

    h = harness_factory(twin=FlippedTwin())
    task_id = h.run(max_replans=0)
    task = h.store.require_task(task_id)
    assert task.status is Status.succeeded and task.result.orientation_error_deg < 1e-3


def test_grasp_and_release_skip_sampling(harness_factory) -> None:
    plan = PlanSkeleton(
        steps=[
            PlanStep(primitive="grasp", object="box"),
            PlanStep(primitive="moveto", object="box", params={"place": "target"}),
            PlanStep(primitive="release"),
        ]
    )
    h = harness_factory(planner=ScriptedPlannerClient(plans=[plan]))
    task_id = h.run()
    assert [(k[0], k[2]) for k in kinds(h, task_id)] == [
        ("plan", None),
        ("execute", 0),
        ("sample", 1),
        ("select", 1),
        ("execute", 1),
        ("execute", 2),
    ]
    grasp, moveto, release = h.executor.step_calls
    assert grasp.subgoal == h.scene.objects[0].pose  # the object's current pose
    assert moveto.subgoal is not None and release.subgoal is None
    # the twin checks the carry's reach with the grasp transform the executor reported after the grasp
    (sample,) = h.twin.requests
    assert sample.held_in_hand == SCRIPTED_GRASP
    assert h.store.require_task(task_id).status is Status.succeeded


PICK_PLAN = PlanSkeleton(
    steps=[
        PlanStep(primitive="grasp", object="box"),
        PlanStep(primitive="moveto", object="box", params={"place": "target"}),
        PlanStep(primitive="release"),
    ]
)


def test_a_failed_carry_releases_the_object_before_the_replan(harness_factory) -> None:
    # grasp succeeds, the carry fails out of reach with the box in the hand; the replan is a push
    h = harness_factory(
        planner=ScriptedPlannerClient(plans=[PICK_PLAN, PUSH_PLAN]), outcomes=[None, ErrorCode.out_of_reach]
    )
    task_id = h.run()
    assert h.store.require_task(task_id).status is Status.succeeded
    labels = [c.step.label() for c in h.executor.step_calls]
    assert labels == ["grasp(box)", "moveto(box, place=target)", "release()", "push(box, place=target)"]
    reflect = next(j for j in h.store.list_jobs(task_id) if j.kind is JobKind.reflect)
    assert h.executor.step_calls[2].step_id == f"{reflect.id}-release"
    assert reflect.summary["released"] == {"held": "box", "success": True}
    # the reflector saw the state after the release (its observation comes after the release step)
    assert h.planner.reflect_requests[0].error.code is ErrorCode.out_of_reach
    # a redelivered reflect job releases nothing twice (same step id: the executor dedupes)
    h.runner.run(reflect.id)
    assert len(h.executor.step_calls) == 4


def test_no_release_when_nothing_is_held_or_no_replan_follows(harness_factory) -> None:
    # the grasp itself failed: the hand holds nothing, no extra step
    h = harness_factory(
        planner=ScriptedPlannerClient(plans=[PICK_PLAN, PUSH_PLAN]), outcomes=[ErrorCode.no_grasp_found]
    )
    task_id = h.run()
    assert [c.step.label() for c in h.executor.step_calls] == ["grasp(box)", "push(box, place=target)"]
    reflect = next(j for j in h.store.list_jobs(task_id) if j.kind is JobKind.reflect)
    assert "released" not in reflect.summary
    # the carry failed but no replan is left: the attempt's state is final, nothing is sent
    h = harness_factory(planner=ScriptedPlannerClient(plans=[PICK_PLAN]), outcomes=[None, ErrorCode.out_of_reach])
    task_id = h.run(max_replans=0)
    assert h.store.require_task(task_id).status is Status.failed
    assert [c.step.label() for c in h.executor.step_calls] == ["grasp(box)", "moveto(box, place=target)"]


def test_a_failed_tool_push_releases_the_tool(harness_factory) -> None:
    tool_plan = PlanSkeleton(
        steps=[
            PlanStep(primitive="push", object="box", params={"place": "target", "tool": "hook"}),
            PlanStep(primitive="release"),
        ]
    )
    h = harness_factory(planner=ScriptedPlannerClient(plans=[tool_plan, PUSH_PLAN]), outcomes=[ErrorCode.push_stalled])
    task_id = h.run()
    assert [c.step.label() for c in h.executor.step_calls] == [
        "push(box, place=target, tool=hook)",
        "release()",
        "push(box, place=target)",
    ]
    reflect = next(j for j in h.store.list_jobs(task_id) if j.kind is JobKind.reflect)
    assert reflect.summary["released"]["held"] == "hook"


def test_planner_outage_ends_the_task_with_a_clear_error_and_no_reflection(harness_factory) -> None:
    down = ErrorInfo(code=ErrorCode.service_unavailable, message="cannot reach the planner service at http://x")
    h = harness_factory(planner=ScriptedPlannerClient(plan_error=down))
    task_id = h.run()
    task = h.store.require_task(task_id)
    assert task.status is Status.failed and task.error == down
    assert "cannot reach the planner" in task.result.message
    assert kinds(h, task_id) == [("plan", 0, None, "failed")]
    assert h.store.read_events(task_id)[-1].type == "task.failed"


def test_cancelled_task_runs_no_more_jobs(harness_factory) -> None:
    h = harness_factory()
    task_id = h.submit()
    h.runner.run(h.queue.pop())  # plan
    answer = h.http.post(f"/v1/tasks/{task_id}/cancel")
    assert answer.status_code == 200 and answer.json()["status"] == "cancelled"
    h.queue.drain()
    assert h.twin.requests == []
    assert [k[3] for k in kinds(h, task_id)] == ["succeeded", "cancelled"]
    assert h.http.post(f"/v1/tasks/{task_id}/cancel").status_code == 200
    done = harness_factory()
    finished = done.run()
    again = done.http.post(f"/v1/tasks/{finished}/cancel")
    assert again.status_code == 409 and "already finished" in again.json()["detail"]


def test_task_seed_option_drives_the_episode_seed(harness_factory) -> None:
    h = harness_factory()
    task_id = h.run(seed=7)
    assert h.store.require_task(task_id).seed == 7
    assert h.executor.episodes[0].seed == 7
    assert h.twin.requests[0].seed == derive_seed(7, 0, 0)


def test_custom_scene_with_explicit_spec_keeps_the_spec(harness_factory) -> None:
    spec = scene_dict()
    spec["objects"][0]["mass"] = 1.25
    h = harness_factory()
    task_id = h.run(spec)
    assert h.store.get_scene(task_id).objects[0].mass == 1.25
    assert h.executor.episodes[0].scene.objects[0].mass == 1.25


def test_a_push_that_stops_with_the_object_on_its_target_ends_the_task_succeeded(harness_factory) -> None:
    """A stalled push whose object already rests within the tolerance is a success, not a replan; one that stops
    short (or a failed grasp, whose object may be in the hand) is still reflected on and replanned."""
    from gateway_fakes import ScriptedExecutorClient

    class StopsOnTarget(ScriptedExecutorClient):
        """Fails the first step with push_stalled, leaving the box ``offset`` m from its target pose."""

        def __init__(self, scene, offset: float) -> None:  # type: ignore[no-untyped-def]
            super().__init__(scene, [ErrorCode.push_stalled])
            self.offset = offset

        def step(self, episode_id: str, request: StepRequest):  # type: ignore[no-untyped-def]
            if self.outcomes:
                t = self.scene.target.pose
                self.poses["box"] = Pose(
                    position=(t.position[0] + self.offset, *t.position[1:]), orientation=t.orientation
                )
            return super().step(episode_id, request)

    for offset, replans in ((0.01, 0), (0.05, 1)):
        h = harness_factory()
        h.executor = StopsOnTarget(h.scene, offset)
        h.clients.executor = h.executor
        task_id = h.run()
        task = h.store.require_task(task_id)
        assert task.status is Status.succeeded and task.result.replans == replans, (offset, task.result)
        if replans == 0:
            assert "stopped with push_stalled" in task.result.message
            assert task.result.position_error_m is not None and task.result.position_error_m < 0.03
            assert [k[0] for k in kinds(h, task_id)] == ["plan", "sample", "select", "execute"]
