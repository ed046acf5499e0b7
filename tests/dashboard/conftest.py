"""A live gateway for the dashboard tests: the embedded stack's real apps, the gateway on a real loopback socket.

Jobs run in a background thread that drains the embedded stack's inline queue, so a task submitted from
the browser runs while the page watches it (as with Celery workers, minus Redis and the processes).
"""

from __future__ import annotations

import shutil
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import uvicorn

from adaptpnp_cli.embedded import EmbeddedStack
from tests.helpers import free_port

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


@dataclass
class LiveGateway:
    url: str
    stack: EmbeddedStack
    artifact_dir: Path


@pytest.fixture(scope="module")
def live_gateway(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveGateway]:
    artifacts = tmp_path_factory.mktemp("dashboard") / "artifacts"
    with EmbeddedStack(artifacts) as stack:
        port = free_port()
        config = uvicorn.Config(stack.gateway_app, host="127.0.0.1", port=port, lifespan="off", log_level="warning")
        server = uvicorn.Server(config)
        serving = threading.Thread(target=server.run, name="dashboard-uvicorn", daemon=True)
        serving.start()
        stop = threading.Event()

        def work() -> None:
            while not stop.is_set():
                if stack.queue.drain() == 0:
                    time.sleep(0.05)

        worker = threading.Thread(target=work, name="dashboard-jobs", daemon=True)
        worker.start()
        deadline = time.monotonic() + 20
        while not server.started:
            if time.monotonic() > deadline:
                raise RuntimeError("uvicorn did not start within 20 s")
            time.sleep(0.05)
        try:
            yield LiveGateway(f"http://127.0.0.1:{port}", stack, artifacts)
        finally:
            stop.set()
            server.should_exit = True
            serving.join(timeout=10)
            worker.join(timeout=60)


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    if not Path(CHROMIUM).exists() and shutil.which("chromium") is None:
        pytest.skip("Debian's chromium is not installed (apt-get install -y chromium); .ci/run installs it")
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="playwright is in the dev extra: pip install -e .[dev]"
    )
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(
            executable_path=CHROMIUM if Path(CHROMIUM).exists() else shutil.which("chromium"), args=CHROMIUM_ARGS
        )
        try:
            yield b
        finally:
            b.close()
