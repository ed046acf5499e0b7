"""The benchmark tasks of the paper's Table I, registered by name.

Each task is one module with a docstring stating its description, randomisation and
success condition, a seeded ``make_scene(seed)`` that returns a plain :class:`SceneSpec`
(same seed, same scene) and a scripted ``oracle_plan(description)``, both registered in
its :class:`BenchmarkTask`.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable
from dataclasses import dataclass

from adaptpnp.contracts.observation import SceneDescription
from adaptpnp.contracts.plan import PlanSkeleton
from adaptpnp.contracts.scene import SceneSpec

#: A task's scripted planner: the known-correct plan skeleton for a description of one of its scenes.
OraclePlan = Callable[[SceneDescription], PlanSkeleton]


@dataclass(frozen=True)
class BenchmarkTask:
    """A registered task: its name, family, description, default instruction, seeded scene and oracle.

    ``make_scene(seed)`` is the task's scene for a seed, named :func:`scene_name` (``"<task>-<seed>"``).
    ``oracle_plan(description)`` is the task's known-correct plan skeleton (a scripted oracle, as in
    ravens), read from the scene's description only; the oracle planner backend answers with it
    (:func:`task_for_scene` finds the task of a scene). None for a task without one.
    """

    name: str
    kind: str
    description: str
    instruction: str
    make_scene: Callable[[int], SceneSpec]
    oracle_plan: OraclePlan | None = None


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


# A task's scene is named "<task>-<seed>" ("tool_hook-3" is seed 3 of tool_hook): the scene name is how a
# scene description says which task it belongs to. scene_name writes the rule, task_of_scene reads it back.
_SCENE_NAME = re.compile(r"^(?P<task>.+)-(?P<seed>\d+)$")


def scene_name(task: str, seed: int) -> str:
    """The name of a task's scene for a seed (``"tool_hook-3"``); each task's ``make_scene`` names its scene so."""
    return f"{task}-{seed}"


def task_of_scene(name: str) -> str | None:
    """The task name a scene name carries (``"tool_hook-3"`` -> ``"tool_hook"``: the part before the last
    ``-<seed>``), or None when it has no ``-<seed>`` suffix. The task need not be registered."""
    m = _SCENE_NAME.match(name.strip())
    return m.group("task") if m else None


def task_for_scene(name: str) -> BenchmarkTask | None:
    """The registered task a scene name belongs to (:func:`task_of_scene`), or None."""
    task = task_of_scene(name)
    return REGISTRY.get(task) if task is not None else None


#: The paper's Table I order; each module registers its task on import.
TASK_MODULES = ("box", "book", "edge", "wall", "slope", "slot", "tool_hook", "tool_pusher")

for _module in TASK_MODULES:
    importlib.import_module(f"adaptpnp.benchmarks.{_module}")
