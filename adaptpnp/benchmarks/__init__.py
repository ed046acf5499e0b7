"""The benchmark tasks of the paper's Table I, registered by name.

Each task is one module with a docstring stating its description, randomisation and
success condition, and a seeded ``make_scene(seed)`` that returns a plain :class:`SceneSpec`
(same seed, same scene).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass

from adaptpnp.contracts.scene import SceneSpec


@dataclass(frozen=True)
class BenchmarkTask:
    """A registered task: its name, family, description, default instruction and seeded scene."""

    name: str
    kind: str
    description: str
    instruction: str
    make_scene: Callable[[int], SceneSpec]


REGISTRY: dict[str, BenchmarkTask] = {}


def register(task: BenchmarkTask) -> BenchmarkTask:
    """Add a task to the registry (names are unique)."""
    if task.name in REGISTRY:
        raise ValueError(f"benchmark {task.name!r} is registered twice")
    REGISTRY[task.name] = task
    return task


def get(name: str) -> BenchmarkTask:
    """The task called ``name``; ``KeyError`` listing the registered names otherwise."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown benchmark {name!r}; known benchmarks: {', '.join(sorted(REGISTRY))}") from None


def names() -> list[str]:
    """Registered task names, sorted."""
    return sorted(REGISTRY)


#: The paper's Table I order; each module registers its task on import.
TASK_MODULES = ("box", "book", "edge", "wall", "slope", "slot", "tool_hook", "tool_pusher")

for _module in TASK_MODULES:
    importlib.import_module(f"adaptpnp.benchmarks.{_module}")
