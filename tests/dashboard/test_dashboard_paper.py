"""The dashboard's copy of the paper's tables (static/paper.json) is the paper module's data."""

from __future__ import annotations

import json
from pathlib import Path

from adaptpnp_cli.bench import paper
from services.gateway.dashboard.routes import STATIC_DIR


def test_paper_json_matches_the_paper_module() -> None:
    data = json.loads((Path(STATIC_DIR) / "paper.json").read_text())
    assert data["task_order"] == list(paper.TASK_ORDER)
    assert data["task_labels"] == paper.TASK_LABELS
    assert data["trials"] == paper.PAPER_TRIALS
    assert data["table_ii"] == paper.PAPER_TABLE_II
    assert data["table_iv"] == paper.PAPER_TABLE_IV
