"""Soak variants (``@pytest.mark.soak``) run only with ADAPTPNP_SOAK=1, so the default run stays under five minutes."""

from __future__ import annotations

import os

import pytest


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if os.environ.get("ADAPTPNP_SOAK") == "1":
        return
    skip = pytest.mark.skip(reason="soak variant: set ADAPTPNP_SOAK=1 to run it")
    for item in items:
        if "soak" in item.keywords:
            item.add_marker(skip)
