"""The log format and the context ids, without a task (fast)."""

from __future__ import annotations

import io
import json
import logging

import pytest

from services.common.logging import (
    HEADERS,
    JsonFormatter,
    LogSettings,
    TextFormatter,
    bind,
    configure_logging,
    context_from_headers,
    context_headers,
    current,
)


@pytest.fixture(autouse=True)
def _restore_root_logger():
    root = logging.getLogger()
    saved = (list(root.handlers), root.level)
    yield
    root.handlers[:] = saved[0]
    root.setLevel(saved[1])


def test_bind_nests_and_restores() -> None:
    assert current() == {}
    with bind(task_id="t1", attempt=0):
        with bind(job_id="j1", step=2):
            assert current() == {"task_id": "t1", "attempt": 0, "job_id": "j1", "step": 2}
        assert current() == {"task_id": "t1", "attempt": 0}
    assert current() == {}


def test_headers_round_trip_and_drop_bad_values() -> None:
    with bind(task_id="t1", job_id="j1", attempt=3, step=1):
        headers = context_headers()
    assert headers[HEADERS["task_id"]] == "t1"
    assert context_from_headers({k.lower(): v for k, v in headers.items()}) == {
        "task_id": "t1",
        "job_id": "j1",
        "attempt": 3,
        "step": 1,
    }
    assert context_from_headers({HEADERS["attempt"]: "x", HEADERS["task_id"]: "y" * 500}) == {}


def test_json_lines_carry_ids_extras_and_exceptions() -> None:
    buf = io.StringIO()
    configure_logging("unit", LogSettings(format="json", level="INFO"), stream=buf)
    log = logging.getLogger("adaptpnp.test")
    try:
        with bind(task_id="t9", job_id="j9", attempt=1, step=0):
            log.info("hello %s", "world", extra={"kind": "plan"})
            try:
                raise ValueError("boom")
            except ValueError:
                log.exception("failed")
        log.info("outside")
    finally:
        configure_logging("unit", LogSettings(format="text"))
    first, second, third = (json.loads(line) for line in buf.getvalue().splitlines())
    assert first["message"] == "hello world" and first["kind"] == "plan" and first["service"] == "unit"
    assert (first["task_id"], first["job_id"], first["attempt"], first["step"]) == ("t9", "j9", 1, 0)
    assert "ValueError: boom" in second["exception"]
    assert "task_id" not in third


def test_text_format_shows_the_ids() -> None:
    record = logging.LogRecord("adaptpnp.x", logging.INFO, __file__, 1, "moved", (), None)
    with bind(task_id="abcdef0123456789", attempt=2):
        text = TextFormatter().format(record)
        line = json.loads(JsonFormatter("s").format(record))
    assert "task_id=abcdef01" in text and "attempt=2" in text and text.endswith("moved")
    assert line["task_id"] == "abcdef0123456789"


def test_auto_format_is_text_on_a_terminal() -> None:
    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    buf = Tty()
    configure_logging("unit", LogSettings(format="auto"), stream=buf)
    try:
        logging.getLogger("adaptpnp.test").warning("plain")
    finally:
        configure_logging("unit", LogSettings(format="text"))
    assert "WARNING" in buf.getvalue() and not buf.getvalue().startswith("{")
