"""The dashboard's routes (a thin adapter): the page, its static files and read-only JSON, artefacts, replays.

``GET /`` and ``/dashboard/static/*`` are open (they hold no data); every ``/dashboard/api/*`` route takes the
same caller dependency as the public API (the API key, when keys are set) and shows a caller only their
own tasks. None of these routes is in the OpenAPI document: they serve the page, not API clients.
"""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import AsyncIterator, Callable
from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Query, Request
from fastapi import Path as PathParam
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse, HTMLResponse, StreamingResponse

from adaptpnp.contracts import ErrorCode, Task
from services.common.http import ServiceError
from services.gateway.dashboard.replay import NoRecordingError, replay_file
from services.gateway.dashboard.views import ArtifactNotFoundError, artifact_path, list_tasks, task_view
from services.gateway.store import Store

STATIC_DIR = Path(__file__).parent / "static"

#: Static files the page loads, name -> media type.
STATIC_FILES = {
    "app.js": "text/javascript",
    "style.css": "text/css",
    "paper.json": "application/json",
}

TaskIdParam = Annotated[str, PathParam(pattern=r"^[A-Za-z0-9_.:-]{1,128}$")]


def _no_caller() -> None:
    return None


def dashboard_router(
    store: Store,
    artifact_dir: str | Path,
    *,
    caller: Callable[..., Any] | None = None,
    list_interval_s: float = 1.0,
) -> APIRouter:
    """The dashboard's routes over ``store``; ``caller`` is the API's caller dependency (its ``owner`` is read)."""
    router = APIRouter(include_in_schema=False)
    who_dep = Depends(caller or _no_caller)  # a default, not an Annotated alias: annotations are strings here

    def owner_of(who: Any) -> str | None:
        return getattr(who, "owner", None)

    def visible_task(task_id: str, who: Any) -> Task:
        task = store.get_task(task_id)
        if task is None or getattr(task, "owner", None) != owner_of(who):  # another caller's task stays hidden
            raise ServiceError(404, ErrorCode.invalid_request, f"no task {task_id!r}; the task list shows yours")
        return task

    @router.get("/", response_class=HTMLResponse)
    def dashboard_page() -> HTMLResponse:
        return HTMLResponse((STATIC_DIR / "index.html").read_text(), headers={"Cache-Control": "no-cache"})

    @router.get("/dashboard/static/{name}")
    def dashboard_static(name: str) -> FileResponse:
        if name not in STATIC_FILES:
            raise ServiceError(404, ErrorCode.invalid_request, f"no dashboard file {name!r}")
        return FileResponse(STATIC_DIR / name, media_type=STATIC_FILES[name], headers={"Cache-Control": "no-cache"})

    @router.get("/dashboard/api/tasks")
    def dashboard_tasks(
        status: Annotated[str | None, Query(max_length=20)] = None,
        benchmark: Annotated[str | None, Query(max_length=64)] = None,
        q: Annotated[str | None, Query(max_length=200)] = None,
        limit: Annotated[int, Query(ge=1, le=1000)] = 100,
        who: Any = who_dep,
    ) -> dict[str, Any]:
        rows = list_tasks(store, status=status, benchmark=benchmark, text=q, owner=owner_of(who), limit=limit)
        return {"tasks": rows}

    @router.get("/dashboard/api/tasks/stream")
    async def dashboard_task_stream(request: Request, who: Any = who_dep) -> StreamingResponse:
        """Server-sent ``tasks`` events: the newest 200 task rows whenever any of them changed."""
        owner = owner_of(who)

        async def stream() -> AsyncIterator[str]:
            last_sig = None
            last_sent = time.monotonic()
            while not await request.is_disconnected():
                rows = await run_in_threadpool(list_tasks, store, owner=owner, limit=200)
                sig = [(r["id"], r["status"], r["updated_at"]) for r in rows]
                if sig != last_sig:
                    last_sig = sig
                    last_sent = time.monotonic()
                    yield f"event: tasks\ndata: {json.dumps({'tasks': rows}, separators=(',', ':'))}\n\n"
                elif time.monotonic() - last_sent > 15:
                    last_sent = time.monotonic()
                    yield ": heartbeat\n\n"
                await asyncio.sleep(list_interval_s)

        return StreamingResponse(
            stream(), media_type="text/event-stream", headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"}
        )

    @router.get("/dashboard/api/tasks/{task_id}")
    def dashboard_task(task_id: TaskIdParam, who: Any = who_dep) -> dict[str, Any]:
        return task_view(store, visible_task(task_id, who), artifact_dir)

    @router.get("/dashboard/api/tasks/{task_id}/artifacts/{name}")
    def dashboard_artifact(task_id: TaskIdParam, name: str, who: Any = who_dep) -> FileResponse:
        visible_task(task_id, who)
        try:
            return FileResponse(artifact_path(artifact_dir, task_id, name))
        except ArtifactNotFoundError as exc:
            raise ServiceError(404, ErrorCode.invalid_request, str(exc)) from exc

    @router.get("/dashboard/api/tasks/{task_id}/replay")
    async def dashboard_replay(task_id: TaskIdParam, who: Any = who_dep) -> FileResponse:
        """The task's replay GIF (rendered on first request, seconds for a few steps)."""
        await run_in_threadpool(visible_task, task_id, who)
        try:
            path = await run_in_threadpool(replay_file, store, task_id, artifact_dir)
        except NoRecordingError as exc:
            raise ServiceError(404, ErrorCode.invalid_request, str(exc)) from exc
        return FileResponse(path, media_type="image/gif")

    return router
