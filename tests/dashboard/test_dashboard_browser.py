"""The dashboard in a real headless Chromium (Debian's), driven by Playwright, against a live gateway.

Submits a Box task from the form, watches the timeline fill in while the jobs run, opens the candidates
(four images, the chosen one marked) and the replay, checks the list and the benchmark page, and saves
screenshots under the test's tmp dir (``dashboard-*.png``; the path is printed).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow


def test_submit_box_watch_it_live_open_candidates_and_replay(live_gateway, browser, tmp_path: Path) -> None:
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    shots = tmp_path / "screenshots"
    shots.mkdir()

    page.goto(f"{live_gateway.url}/#/submit")
    page.wait_for_selector("[data-testid=submit-benchmark] option[value=box]", state="attached")
    page.select_option("[data-testid=submit-benchmark]", "box")
    assert page.input_value("[data-testid=submit-instruction]"), "the form did not prefill the task's instruction"
    page.screenshot(path=str(shots / "dashboard-submit.png"))
    page.click("[data-testid=submit-button]")
    page.wait_for_url("**/#/task/*")
    task_id = page.url.rsplit("/", 1)[-1]

    # the timeline fills in while the task runs: sample how many job chips the page shows
    seen: list[int] = []
    statuses: set[str] = set()
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        seen.append(page.locator("[data-testid=job-chip]").count())
        statuses.update(page.locator("[data-testid=job-chip]").evaluate_all("els => els.map(e => e.dataset.status)"))
        status = page.locator("h1 [data-testid=status]").first
        if status.count() and status.inner_text() in ("succeeded", "failed", "cancelled"):
            break
        time.sleep(0.1)
    final = page.locator("h1 [data-testid=status]").first.inner_text()
    assert final == "succeeded", f"the Box task ended {final}"
    grew = sorted(set(seen))
    assert len(grew) >= 3 and grew[0] < grew[-1], f"the timeline did not fill in live: chip counts seen {grew}"
    jobs = live_gateway.stack.jobs(task_id)
    page.wait_for_function(f"document.querySelectorAll('[data-testid=job-chip]').length === {len(jobs)}")
    assert "running" in statuses or "queued" in statuses, f"never saw a job before it finished: {statuses}"
    assert page.locator("[data-testid=skeleton] li").count() >= 1
    assert page.locator("[data-testid=outcome]").inner_text() == "target reached"
    assert "tolerance" in page.locator("[data-testid=position-error]").inner_text()
    if any(j.error for j in jobs):  # the offline planner's first Box attempt fails and is reflected on
        assert page.locator("[data-testid=job-error]").count() >= 1
        assert page.locator("[data-testid=reflection]").count() >= 1
    page.wait_for_function(
        "[...document.querySelectorAll('[data-testid=observation-img]')].every(i => i.dataset.loaded === '1')"
    )
    page.screenshot(path=str(shots / "dashboard-task.png"), full_page=True)

    # candidates: four rendered images, scores, the chosen one marked
    page.locator("[data-testid=candidates-toggle] summary").first.click()
    page.wait_for_function(
        "[...document.querySelectorAll('[data-testid=candidate] img')].length >= 1 && "
        "[...document.querySelectorAll('[data-testid=candidate] img')].every(i => i.dataset.loaded === '1')"
    )
    cards = page.locator("[data-testid=candidate]")
    assert cards.count() == 4, cards.count()
    assert page.locator("[data-testid=candidate][data-chosen='1']").count() == 1
    assert "score" in cards.first.inner_text()
    page.locator("[data-testid=candidates]").first.screenshot(path=str(shots / "dashboard-candidates.png"))

    # replay: rendered server-side from the recorded motion
    page.click("[data-testid=replay-button]")
    page.wait_for_selector("[data-testid=replay-img][data-loaded='1']", timeout=90_000)
    natural = page.eval_on_selector("[data-testid=replay-img]", "i => [i.naturalWidth, i.naturalHeight]")
    assert natural[0] > 0 and natural[1] > 0, natural
    page.screenshot(path=str(shots / "dashboard-replay.png"), full_page=True)

    # the list shows it, live over SSE
    page.goto(f"{live_gateway.url}/#/")
    page.wait_for_selector(f"[data-testid=task-row][data-task='{task_id}']")
    page.select_option("[data-testid=filter-status]", "failed")
    assert page.locator(f"[data-testid=task-row][data-task='{task_id}']").count() == 0
    page.select_option("[data-testid=filter-status]", "succeeded")
    assert page.locator(f"[data-testid=task-row][data-task='{task_id}']").count() == 1
    page.screenshot(path=str(shots / "dashboard-list.png"))

    # the benchmark page: a results.json beside the paper's rows
    results = tmp_path / "results.json"
    results.write_text(
        json.dumps(
            {
                "planner": "offline",
                "method": "adaptpnp",
                "tasks_run": ["box", "book"],
                "tasks": {
                    "box": {"successes": 9, "trials": 10, "errored": 0},
                    "book": {"successes": 6, "trials": 10, "errored": 1},
                },
            }
        )
    )
    page.goto(f"{live_gateway.url}/#/bench")
    page.set_input_files("[data-testid=bench-file]", str(results))
    page.wait_for_selector("[data-testid=ours-row]")
    ours = page.locator("[data-testid=ours-row]").inner_text()
    assert "9/10" in ours and "6/10 (1 errored)" in ours
    adapt = page.locator("[data-testid=paper-row]", has_text="AdaptPNP (paper)").first.inner_text()
    assert "9/10" in adapt and "7/10" in adapt  # the paper's Box and Book
    page.screenshot(path=str(shots / "dashboard-bench.png"))

    assert not errors, errors
    print(f"dashboard screenshots: {shots}")
