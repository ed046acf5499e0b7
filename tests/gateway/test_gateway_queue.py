"""The domain job queue: the inline queue of embedded mode and tests."""

from __future__ import annotations

from services.gateway.queue import InlineQueue


def test_inline_queue_runs_jobs_enqueued_during_a_drain() -> None:
    ran = []
    queue = InlineQueue()

    def handler(job_id: str) -> None:
        ran.append(job_id)
        if job_id == "a":
            queue.enqueue("b")
            assert ran == ["a"]  # not run re-entrantly: appended, picked up after this job

    queue.bind(handler)
    queue.enqueue("a")
    assert ran == []
    assert queue.drain() == 2 and ran == ["a", "b"] and len(queue) == 0
    auto = InlineQueue(ran.append, auto_drain=True)
    auto.enqueue("c")
    assert ran[-1] == "c"
