"""The dashboard with API keys on: nothing without a key, the caller's own tasks with it (images included)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import fakeredis
import httpx
import pytest
import uvicorn

from services.gateway.app import create_app
from services.gateway.queue import InlineQueue
from services.gateway.settings import GatewaySettings
from tests.helpers import free_port

pytestmark = pytest.mark.slow

KEY = "dashboard-test-key-0123456789abcdef"


def test_the_page_asks_for_a_key_and_then_shows_the_callers_task(live_gateway, browser, tmp_path: Path) -> None:
    settings = GatewaySettings(artifact_dir=str(tmp_path / "artifacts"), key_prefix="dash-keys", api_keys=KEY)
    queue = InlineQueue()
    app = create_app(settings, redis=fakeredis.FakeRedis(), queue=queue, clients=live_gateway.stack.clients)
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, lifespan="off", log_level="warning"))
    threading.Thread(target=server.run, daemon=True).start()
    stop = threading.Event()

    def work() -> None:
        while not stop.is_set():
            if queue.drain() == 0:
                time.sleep(0.05)

    worker = threading.Thread(target=work, daemon=True)
    worker.start()
    while not server.started:
        time.sleep(0.05)
    base = f"http://127.0.0.1:{port}"
    try:
        assert httpx.get(f"{base}/dashboard/api/tasks").status_code == 401
        assert httpx.get(f"{base}/").status_code == 200  # the page itself holds no data
        r = httpx.post(
            f"{base}/v1/tasks",
            json={"instruction": "push the box", "scene": {"benchmark": "box"}, "options": {"max_replans": 1}},
            headers={"Authorization": f"Bearer {KEY}"},
        )
        assert r.status_code == 202, r.text
        task_id = r.json()["task_id"]
        page = browser.new_page()
        page.goto(f"{base}/#/")
        page.wait_for_selector("[data-testid=banner]:not(.hidden)")
        assert "API key" in page.inner_text("[data-testid=banner]")
        page.fill("[data-testid=api-key]", KEY)
        page.click("#key-form button")
        page.wait_for_selector(f"[data-testid=task-row][data-task='{task_id}']")
        page.click(f"[data-testid=task-row][data-task='{task_id}']")
        page.wait_for_function(
            "document.querySelector('h1 [data-testid=status]') && "
            "['succeeded','failed'].includes(document.querySelector('h1 [data-testid=status]').innerText)",
            timeout=120_000,
        )
        page.wait_for_selector("[data-testid=observation-img][data-loaded='1']")
        page.screenshot(path=str(tmp_path / "dashboard-keys.png"))
        assert page.evaluate("localStorage.getItem('adaptpnp.apiKey')") == KEY
    finally:
        stop.set()
        server.should_exit = True
        worker.join(timeout=60)
