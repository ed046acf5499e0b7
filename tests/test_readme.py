"""The README stays true: its test command is what CI runs, and it lists every setting."""

from __future__ import annotations

import re
from pathlib import Path

from adaptpnp_cli.settings_doc import settings_markdown

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_ci_runs_exactly_the_readme_test_command() -> None:
    blocks = re.findall(r"```bash\n(.*?)```", README, flags=re.S)
    test_cmd = next(line for b in blocks for line in b.splitlines() if "pytest" in line and "pip install" in line)
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert test_cmd.strip() in [line.strip() for line in ci]


def test_readme_embeds_the_current_settings_table() -> None:
    start, end = "<!-- settings:begin -->\n", "<!-- settings:end -->"
    embedded = README.split(start, 1)[1].split(end, 1)[0]
    assert embedded.strip() == settings_markdown().strip(), (
        "run `python -m adaptpnp_cli.settings_doc` to refresh README.md"
    )
