"""Structured logs: one JSON object per line, with the task's ids on every line of its work.

A task's work runs in several processes (gateway, Celery workers, planner, twin, executor). The ids of
the work in hand (``task_id``, ``job_id``, ``attempt``, ``step``) live in :mod:`contextvars`:

* the job runner binds them around each job (:func:`bind`),
* the HTTP clients send them as ``X-AdaptPNP-*`` headers (:func:`context_headers`) and every service app
  binds them back for the request (:class:`ContextMiddleware`, installed by ``create_service_app``),
* Celery messages carry them as headers too (:func:`install_celery_context`),

so a line logged anywhere while serving that task carries them, without passing ids through call
signatures. :class:`JsonFormatter` writes the lines; on a terminal :func:`configure_logging` picks a
human-readable line with the same fields instead (``ADAPTPNP_LOG_FORMAT`` overrides: ``json`` or ``text``).
"""

from __future__ import annotations

import contextvars
import json
import logging
import os
import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from datetime import UTC, datetime
from typing import Any, TextIO

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

#: The ids a line of a task's work carries, in the order a text line shows them.
CONTEXT_FIELDS = ("task_id", "job_id", "attempt", "step")

#: HTTP header of each context field (``X-AdaptPNP-Task-Id`` ...).
HEADERS = {name: "X-AdaptPNP-" + "-".join(p.capitalize() for p in name.split("_")) for name in CONTEXT_FIELDS}

_VARS: dict[str, contextvars.ContextVar[Any]] = {
    name: contextvars.ContextVar(f"adaptpnp_{name}", default=None) for name in CONTEXT_FIELDS
}

#: Attributes every ``LogRecord`` has; anything else on a record was passed with ``extra=`` and is logged too.
_RECORD_ATTRS = set(logging.LogRecord("", 0, "", 0, "", (), None).__dict__) | {
    "message",
    "asctime",
    "color_message",  # uvicorn's coloured copy of the message
    *CONTEXT_FIELDS,
}


class LogSettings(BaseSettings):
    """How every process logs (environment variables ``ADAPTPNP_LOG_*``)."""

    model_config = SettingsConfigDict(env_prefix="ADAPTPNP_LOG_", extra="ignore")

    format: str = Field(
        default="auto",
        pattern="^(auto|json|text)$",
        description="Log line format: 'json' (one JSON object per line with task_id, job_id, attempt and step on "
        "every line of a task's work), 'text' (the same fields, human-readable) or 'auto' (text on a terminal, "
        "json otherwise).",
    )
    level: str = Field(default="INFO", description="Lowest level logged (DEBUG, INFO, WARNING, ERROR).")


def current() -> dict[str, Any]:
    """The context ids set now (unset ones left out)."""
    return {name: var.get() for name, var in _VARS.items() if var.get() is not None}


@contextmanager
def bind(**fields: Any) -> Iterator[None]:
    """Set context ids (``task_id=..., job_id=..., attempt=..., step=...``) for the block; None leaves one as is."""
    tokens = [(_VARS[k], _VARS[k].set(v)) for k, v in fields.items() if k in _VARS and v is not None]
    try:
        yield
    finally:
        for var, token in reversed(tokens):
            var.reset(token)


def context_headers() -> dict[str, str]:
    """The current context ids as HTTP headers, for a call made on a task's behalf."""
    return {HEADERS[k]: str(v) for k, v in current().items()}


def context_from_headers(headers: Mapping[str, str]) -> dict[str, Any]:
    """Context ids from request headers (case-insensitive mapping); bad values are dropped."""
    out: dict[str, Any] = {}
    for name, header in HEADERS.items():
        value = headers.get(header) or headers.get(header.lower())
        if not value or len(value) > 200:
            continue
        if name in ("attempt", "step"):
            try:
                out[name] = int(value)
            except ValueError:
                continue
        else:
            out[name] = value
    return out


class ContextMiddleware:
    """Pure ASGI middleware binding the ``X-AdaptPNP-*`` context headers of a request for its handling."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        with bind(**context_from_headers(headers)):
            await self.app(scope, receive, send)


class ContextFilter(logging.Filter):
    """Copies the context ids onto each record (``record.task_id`` ...), so formatters and tests can read them."""

    def filter(self, record: logging.LogRecord) -> bool:
        for name, var in _VARS.items():
            if not hasattr(record, name):
                setattr(record, name, var.get())
        return True


def _extras(record: logging.LogRecord) -> dict[str, Any]:
    return {k: v for k, v in record.__dict__.items() if k not in _RECORD_ATTRS and not k.startswith("_")}


class JsonFormatter(logging.Formatter):
    """One JSON object per line: time, level, service, logger, message, the context ids, extras, exception."""

    def __init__(self, service: str = "") -> None:
        super().__init__()
        self.service = service

    def format(self, record: logging.LogRecord) -> str:
        line: dict[str, Any] = {
            "time": datetime.fromtimestamp(record.created, UTC).isoformat(timespec="milliseconds"),
            "level": record.levelname.lower(),
            "service": self.service or None,
            "logger": record.name,
            "message": record.getMessage(),
        }
        for name in CONTEXT_FIELDS:
            value = getattr(record, name, None)
            if value is None:
                value = _VARS[name].get()
            if value is not None:
                line[name] = value
        line.update(_extras(record))
        if record.exc_info:
            line["exception"] = self.formatException(record.exc_info)
        return json.dumps({k: v for k, v in line.items() if v is not None}, default=str, separators=(",", ":"))


class TextFormatter(logging.Formatter):
    """A line for people: time, level, logger, the context ids in brackets, the message."""

    def format(self, record: logging.LogRecord) -> str:
        ids = []
        for name in CONTEXT_FIELDS:
            value = getattr(record, name, None)
            if value is None:
                value = _VARS[name].get()
            if value is not None:
                ids.append(f"{name}={str(value)[:8] if name.endswith('_id') else value}")
        when = datetime.fromtimestamp(record.created).strftime("%H:%M:%S")
        text = f"{when} {record.levelname:<7} {record.name}: {record.getMessage()}"
        if ids:
            text = f"{when} {record.levelname:<7} {record.name} [{' '.join(ids)}]: {record.getMessage()}"
        if record.exc_info:
            text += "\n" + self.formatException(record.exc_info)
        return text


def make_handler(service: str = "", *, fmt: str = "json", stream: TextIO | None = None) -> logging.Handler:
    """A stream handler with the context filter and the JSON (``fmt="json"``) or text formatter."""
    handler = logging.StreamHandler(stream or sys.stderr)
    handler.addFilter(ContextFilter())
    handler.setFormatter(JsonFormatter(service) if fmt == "json" else TextFormatter())
    handler._adaptpnp = True  # type: ignore[attr-defined]  # marks our handler, so configuring twice replaces it
    return handler


def configure_logging(service: str, settings: LogSettings | None = None, *, stream: TextIO | None = None) -> None:
    """Install the project's handler on the root logger (replacing one installed before) for process ``service``."""
    s = settings or LogSettings()
    out = stream or sys.stderr
    fmt = s.format
    if fmt == "auto":
        fmt = "text" if hasattr(out, "isatty") and out.isatty() else "json"
    root = logging.getLogger()
    for h in list(root.handlers):
        if getattr(h, "_adaptpnp", False):
            root.removeHandler(h)
    root.addHandler(make_handler(service, fmt=fmt, stream=out))
    root.setLevel(s.level.upper())
    os.environ.setdefault("ADAPTPNP_SERVICE", service)


def install_celery_context(signals: Any) -> None:
    """Carry the context ids in Celery message headers and bind them in the worker around each task.

    ``signals`` is ``celery.signals`` (passed in by the Celery adapter modules, so this module imports no Celery).
    Safe to call more than once: the receivers are connected under fixed ``dispatch_uid`` names.
    """
    tokens: dict[str, list[tuple[contextvars.ContextVar[Any], contextvars.Token[Any]]]] = {}

    def _publish(headers: dict[str, Any] | None = None, **_: Any) -> None:
        if headers is not None:
            headers.update({f"adaptpnp_{k}": v for k, v in current().items()})

    def _prerun(task_id: str | None = None, task: Any = None, **_: Any) -> None:
        request = getattr(task, "request", None)
        fields = {k: getattr(request, f"adaptpnp_{k}", None) for k in CONTEXT_FIELDS}
        tokens[task_id or ""] = [(_VARS[k], _VARS[k].set(v)) for k, v in fields.items() if v is not None]

    def _postrun(task_id: str | None = None, **_: Any) -> None:
        for var, token in reversed(tokens.pop(task_id or "", [])):
            try:
                var.reset(token)
            except ValueError:  # set in another context: clear instead
                var.set(None)

    signals.before_task_publish.connect(_publish, weak=False, dispatch_uid="adaptpnp_log_publish")
    signals.task_prerun.connect(_prerun, weak=False, dispatch_uid="adaptpnp_log_prerun")
    signals.task_postrun.connect(_postrun, weak=False, dispatch_uid="adaptpnp_log_postrun")
