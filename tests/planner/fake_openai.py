"""A local stand-in for an OpenAI-compatible chat-completions server, for tests.

It speaks the real wire protocol (``POST /v1/chat/completions``, OpenAI's answer and error bodies,
``Retry-After`` on 429) and answers from a queue of recorded replies, keeping every request it got
so tests can assert on headers and bodies. :func:`serve` runs it with uvicorn on a free loopback
port in a thread, so the client under test goes through real httpx and real sockets.
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import uvicorn
from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from tests.helpers import free_port


@dataclass
class Reply:
    """One recorded answer: an HTTP status, a JSON body, headers, and an optional delay before answering."""

    status: int
    body: dict[str, Any]
    headers: dict[str, str] = field(default_factory=dict)
    delay_s: float = 0.0


def completion(content: str | dict[str, Any], model: str = "gpt-4o") -> Reply:
    """A 200 chat completion whose ``choices[0].message.content`` is ``content`` (a dict is JSON-encoded)."""
    text = content if isinstance(content, str) else json.dumps(content)
    return Reply(
        200,
        {
            "id": "chatcmpl-test",
            "object": "chat.completion",
            "created": int(time.time()),
            "model": model,
            "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}],
            "usage": {"prompt_tokens": 100, "completion_tokens": 20, "total_tokens": 120},
        },
    )


def error(status: int, message: str, kind: str = "server_error", retry_after: str | None = None) -> Reply:
    """An OpenAI-style error answer."""
    headers = {"retry-after": retry_after} if retry_after is not None else {}
    return Reply(status, {"error": {"message": message, "type": kind, "param": None, "code": None}}, headers)


@dataclass
class Recorded:
    """A request the server got."""

    headers: dict[str, str]
    body: dict[str, Any]

    @property
    def messages(self) -> list[dict[str, Any]]:
        return self.body["messages"]

    def image_urls(self) -> list[str]:
        urls = []
        for m in self.messages:
            if isinstance(m.get("content"), list):
                urls += [p["image_url"]["url"] for p in m["content"] if p.get("type") == "image_url"]
        return urls


class FakeOpenAI:
    """The stand-in server's state and ASGI app."""

    def __init__(self) -> None:
        self.replies: deque[Reply] = deque()
        self.requests: list[Recorded] = []
        self.app = FastAPI()
        self.app.post("/v1/chat/completions")(self._completions)

    def queue(self, *replies: Reply) -> None:
        self.replies.extend(replies)

    def reset(self) -> None:
        self.replies.clear()
        self.requests.clear()

    async def _completions(self, request: Request) -> JSONResponse:
        try:
            body = await request.json()
        except ValueError:
            return JSONResponse(
                error(400, "We could not parse the JSON body of your request.", "invalid_request_error").body, 400
            )
        self.requests.append(Recorded(headers={k.lower(): v for k, v in request.headers.items()}, body=body))
        problem = _check_request(body)
        if problem:
            return JSONResponse(error(400, problem, "invalid_request_error").body, 400)
        if not self.replies:
            return JSONResponse(error(500, "fake server: no recorded reply left").body, 500)
        reply = self.replies.popleft()
        if reply.delay_s:
            await asyncio.sleep(reply.delay_s)
        return JSONResponse(reply.body, reply.status, headers=reply.headers)


def _check_request(body: dict[str, Any]) -> str:
    """What the real API would reject with a 400, or ''."""
    if not isinstance(body.get("model"), str) or not body["model"]:
        return "you must provide a model parameter"
    messages = body.get("messages")
    if not isinstance(messages, list) or not messages:
        return "'messages' must be a non-empty array"
    for i, m in enumerate(messages):
        if m.get("role") not in ("system", "user", "assistant", "tool"):
            return f"messages[{i}].role is invalid"
        content = m.get("content")
        if isinstance(content, list):
            for j, part in enumerate(content):
                if part.get("type") == "text" and not isinstance(part.get("text"), str):
                    return f"messages[{i}].content[{j}].text must be a string"
                if part.get("type") == "image_url":
                    url = part.get("image_url", {}).get("url", "")
                    if not (url.startswith("data:image/") or url.startswith("http")):
                        return f"messages[{i}].content[{j}].image_url.url is not a valid URL"
        elif not isinstance(content, str):
            return f"messages[{i}].content must be a string or an array of parts"
    rf = body.get("response_format")
    if rf is not None and rf.get("type") not in ("text", "json_object", "json_schema"):
        return "response_format.type is invalid"
    return ""


@contextmanager
def serve(fake: FakeOpenAI) -> Iterator[str]:
    """Run ``fake`` with uvicorn on a free loopback port; yields its base URL (``http://127.0.0.1:PORT/v1``)."""
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(fake.app, host="127.0.0.1", port=port, log_level="warning", lifespan="off"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 10
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("fake OpenAI server did not start")
        time.sleep(0.01)
    try:
        yield f"http://127.0.0.1:{port}/v1"
    finally:
        server.should_exit = True
        thread.join(timeout=10)
