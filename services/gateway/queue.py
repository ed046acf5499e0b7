"""Job queues: how a job id reaches the runner (domain code: no Celery, no FastAPI).

:class:`JobQueue` is what the runner and the app enqueue to. ``InlineQueue`` runs jobs in the caller's
thread (embedded mode and tests); the Celery adapter, ``services.gateway.worker.CeleryQueue``, sends
them to the ``episodes`` queue of the Celery workers (distributed mode). Both only carry the job id:
everything else lives in the store, so a redelivered message is harmless.
"""

from __future__ import annotations

import logging
import threading
from collections import deque
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

log = logging.getLogger("adaptpnp.gateway.queue")


@runtime_checkable
class JobQueue(Protocol):
    """Anything that can schedule a job id for the runner."""

    def enqueue(self, job_id: str) -> None:
        """Schedule ``job_id`` to run (at least once)."""
        ...


class InlineQueue:
    """A FIFO of job ids drained in the caller's thread.

    ``enqueue`` only appends (also while a drain is running: the drain picks it up);
    ``drain()`` runs the handler on each id until the queue is empty. With ``auto_drain`` an
    ``enqueue`` made outside a drain drains at once (the call returns when the queue is empty).
    """

    def __init__(self, handler: Callable[[str], Any] | None = None, *, auto_drain: bool = False) -> None:
        self._items: deque[str] = deque()
        self._handler = handler
        self._lock = threading.Lock()
        self._draining = False
        self.auto_drain = auto_drain
        #: Every id ever enqueued, in order (for progress displays and tests).
        self.history: list[str] = []

    def bind(self, handler: Callable[[str], Any]) -> None:
        """Set the function that runs a job id (the runner's ``run``)."""
        self._handler = handler

    @property
    def bound(self) -> bool:
        """Whether a handler is set."""
        return self._handler is not None

    def enqueue(self, job_id: str) -> None:
        self._items.append(job_id)
        self.history.append(job_id)
        if self.auto_drain and not self._draining:
            self.drain()

    def __len__(self) -> int:
        return len(self._items)

    def pending(self) -> list[str]:
        """Ids waiting to run, oldest first."""
        return list(self._items)

    def pop(self) -> str | None:
        """Take the next id without running it (tests use this to simulate redelivery)."""
        return self._items.popleft() if self._items else None

    def drain(self, max_jobs: int | None = None) -> int:
        """Run queued jobs until the queue is empty (or ``max_jobs`` ran); returns how many ran."""
        if self._handler is None:
            raise RuntimeError("InlineQueue has no handler; call bind(runner.run) first")
        ran = 0
        with self._lock:
            self._draining = True
            try:
                while self._items and (max_jobs is None or ran < max_jobs):
                    job_id = self._items.popleft()
                    self._handler(job_id)
                    ran += 1
            finally:
                self._draining = False
        return ran
