"""The VLM path end to end: ``adaptpnp bench --planner openai`` through the stand-in server's messy answers.

The stand-in (``vlm_standin.py``) answers with the offline planner's content in rotating styles (fences, prose,
extra keys, case slips, aliases) and fails each episode's first plan request once (429 or 500); it tests the
protocol, prompts and parsing of the ``openai`` backend, not a model. The full eight-task run is a documented
command (docs/vlm.md); this default-run test runs one task, one trial.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from vlm_standin import STYLES, StandIn, image_tokens, serve


@pytest.fixture(scope="module")
def standin() -> Iterator[tuple[StandIn, str]]:
    s = StandIn()
    with serve(s) as url:
        yield s, url


def test_image_token_estimate_follows_openai_high_detail_tiles() -> None:
    assert image_tokens(320, 240) == 85 + 170  # one 512 px tile
    assert image_tokens(640, 480) == 85 + 170 * 2
    assert image_tokens(4096, 2048) == 85 + 170 * 6  # fit 2048, then shortest side 768: 1536 x 768


def test_bench_through_the_standin_solves_box_with_messy_answers(standin: tuple[StandIn, str], tmp_path: Path) -> None:
    s, url = standin
    env = {
        **os.environ,
        "PLANNER_OPENAI_BASE_URL": url,
        "PLANNER_OPENAI_API_KEY": "standin",
        "PLANNER_MAX_RETRIES": "2",
    }
    cmd = [sys.executable, "-m", "adaptpnp_cli.bench", "--planner", "openai", "--tasks", "box", "--trials", "1",
           "--workers", "1", "--out", str(tmp_path)]  # fmt: skip
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    results = json.loads((tmp_path / "results.json").read_text())
    trial = results["trials"][0]
    assert trial["success"] and not trial["infrastructure_error"], trial["message"]
    usage = results["tasks"]["box"]["model_usage"]
    assert usage == trial["model_usage"]
    assert usage["requests"] >= 3 and usage["images"] >= 2  # a transient retry, a plan and a selection at least
    assert usage["prompt_tokens"] > 500 and usage["completion_tokens"] > 20
    statuses = [c["status"] for c in s.calls]
    assert statuses[0] in (429, 500) and statuses.count(200) >= 2  # the transient failure was retried
    styles = {c["style"] for c in s.calls if c["style"]}
    assert len(styles) >= 2 and styles <= set(STYLES)
