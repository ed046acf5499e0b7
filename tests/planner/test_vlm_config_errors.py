"""Misconfiguration of the VLM endpoint is an error of the setup, not of the method: ``adaptpnp demo`` exits 2.

Runs the real embedded stack (gateway loop, twin, executor in pybullet) with the openai planner pointed at the
local stand-in server answering as a real server would to a bad key (401) or an unknown model (404).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from fake_openai import FakeOpenAI, error

from adaptpnp_cli.embedded import run_demo


@pytest.mark.parametrize(
    ("reply", "setting"),
    [
        (error(401, "Incorrect API key provided: sk-bad***1234.", "invalid_request_error"), "PLANNER_OPENAI_API_KEY"),
        (error(404, "The model `gpt-4q` does not exist or you do not have access to it.", "invalid_request_error"),
         "PLANNER_OPENAI_MODEL"),
    ],
)  # fmt: skip
def test_demo_exits_2_naming_the_setting_to_fix(
    server: tuple[FakeOpenAI, str],
    reply: object,
    setting: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    fake, url = server
    fake.reset()
    fake.queue(reply)  # type: ignore[arg-type]
    monkeypatch.setenv("PLANNER_OPENAI_BASE_URL", url)
    monkeypatch.setenv("PLANNER_OPENAI_API_KEY", "sk-bad-key-000000001234")
    monkeypatch.setenv("PLANNER_OPENAI_MODEL", "gpt-4q")
    code = run_demo(task="box", seed=0, out=tmp_path, planner_backend="openai", quiet=True)
    err = capsys.readouterr().err
    assert code == 2
    assert setting in err and "configuration_error" in err
    assert "sk-bad-key" not in err  # the key is never echoed
    assert len(fake.requests) == 1  # not retried, not replanned, no reflection
