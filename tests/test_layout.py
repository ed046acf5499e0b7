"""The layout rules of DESIGN.md that no linter checks: one concept per file, so no source file grows huge."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: Longest source file outside tests, lines (a file this long holds more than one concept).
MAX_LINES = 700


def test_no_source_file_is_over_the_line_limit() -> None:
    sources = [p for pkg in ("adaptpnp", "adaptpnp_cli", "services") for p in (ROOT / pkg).rglob("*.py")]
    assert len(sources) > 50, "the source packages were not found"
    long = {str(p.relative_to(ROOT)): n for p in sources if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, f"source files over {MAX_LINES} lines (split them by concept): {long}"
