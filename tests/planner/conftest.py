"""Fixtures of the planner suites: a faithful local OpenAI-compatible server (``fake_openai.FakeOpenAI``)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fake_openai import FakeOpenAI, serve


@pytest.fixture(scope="module")
def server() -> Iterator[tuple[FakeOpenAI, str]]:
    """The fake server on a free loopback port, one per test module, and its base URL."""
    fake = FakeOpenAI()
    with serve(fake) as url:
        yield fake, url


@pytest.fixture
def fake(server: tuple[FakeOpenAI, str]) -> FakeOpenAI:
    """The module's fake server with its scripted replies and recorded requests cleared."""
    server[0].reset()
    return server[0]
