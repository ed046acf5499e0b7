"""An in-process HTTP transport: a sync ``httpx`` client calling an ASGI app without a socket.

Embedded mode runs all four services in one process with this transport, so the gateway's
clients speak real HTTP (routing, validation, status codes, JSON) to the real apps; only the
socket is missing. The app runs on an event loop in a helper thread (an anyio blocking
portal); its lifespan runs on :meth:`InProcessTransport.start`.
"""

from __future__ import annotations

import contextlib
from typing import Any

import anyio.from_thread
import httpx


class InProcessTransport(httpx.BaseTransport):
    """Sync transport that hands each request to an ASGI app on a private event loop."""

    def __init__(self, app: Any) -> None:
        self.app = app
        self._stack = contextlib.ExitStack()
        self._portal: anyio.from_thread.BlockingPortal | None = None
        self._asgi = httpx.ASGITransport(app=app)

    def start(self) -> InProcessTransport:
        """Start the event loop thread and run the app's lifespan startup."""
        if self._portal is None:
            self._portal = self._stack.enter_context(anyio.from_thread.start_blocking_portal())
            lifespan = getattr(getattr(self.app, "router", None), "lifespan_context", None)
            if lifespan is not None:
                self._stack.enter_context(self._portal.wrap_async_context_manager(lifespan(self.app)))
        return self

    async def _send(self, request: httpx.Request) -> httpx.Response:
        response = await self._asgi.handle_async_request(request)
        body = await response.aread()
        return httpx.Response(status_code=response.status_code, headers=response.headers, content=body, request=request)

    def handle_request(self, request: httpx.Request) -> httpx.Response:
        """Run one request through the app and return the fully read response."""
        self.start()
        assert self._portal is not None
        request.read()
        return self._portal.call(self._send, request)

    def close(self) -> None:
        """Run the lifespan shutdown and stop the loop thread."""
        self._stack.close()
        self._portal = None


def in_process_client(app: Any, base_url: str, timeout: float = 600.0) -> httpx.Client:
    """A sync ``httpx.Client`` bound to an ASGI app in this process."""
    return httpx.Client(transport=InProcessTransport(app).start(), base_url=base_url, timeout=timeout)
