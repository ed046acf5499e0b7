"""The planner service's modules import each other without cycles: shared types below, orchestration above.

Checked on the import graph (grimp) at two levels: between modules, and between the service's top-level
parts (``base``, ``settings``, ``prompts``, ``offline``, ``backends``, ``app``), each package counted as one.
"""

from __future__ import annotations

import grimp

PLANNER = "services.planner"


def _cycles(graph: grimp.ImportGraph, modules: set[str]) -> list[tuple[str, str]]:
    """Pairs (a, b) of ``modules`` where a imports b directly and b leads back to a."""
    return sorted(
        (a, b)
        for a in modules
        for b in graph.find_modules_directly_imported_by(a)
        if b in modules and b != a and graph.chain_exists(importer=b, imported=a)
    )


def test_no_import_cycle_between_the_planners_modules() -> None:
    graph = grimp.build_graph("services")
    modules = {PLANNER, *graph.find_descendants(PLANNER)}
    assert _cycles(graph, modules) == []


def test_no_import_cycle_between_the_planners_parts() -> None:
    graph = grimp.build_graph("services")
    parts = graph.find_children(PLANNER)
    for part in parts:
        if graph.find_children(part):
            graph.squash_module(part)
    assert {"services.planner.base", "services.planner.offline", "services.planner.backends"} <= parts
    assert _cycles(graph, set(parts)) == []
