"""The gateway's domain modules (the job chain, the store, the queue) import neither FastAPI nor Celery.

Checked on the static import graph (grimp, import-linter's engine), so an import inside a function counts too.
"""

from __future__ import annotations

import pytest

grimp = pytest.importorskip("grimp")

FRAMEWORKS = ("fastapi", "starlette", "celery", "kombu")


def test_domain_modules_reach_no_web_or_queue_framework() -> None:
    graph = grimp.build_graph("services", "adaptpnp", include_external_packages=True)
    domain = sorted(
        m
        for m in graph.modules
        if m.startswith(("services.gateway.jobs", "services.gateway.store", "services.gateway.queue"))
    )
    assert "services.gateway.jobs.runner" in domain
    chains = {(m, f): graph.find_shortest_chain(m, f) for m in domain for f in FRAMEWORKS if graph.chain_exists(m, f)}
    assert not chains, f"domain modules import a framework: {chains}"
