"""The per-process cache of the twin's pybullet worlds, one per scene."""

from __future__ import annotations

import hashlib
import os
import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Generic, Protocol, TypeVar

from adaptpnp.contracts.scene import SceneSpec
from services.twin.settle import TwinWorld


def scene_key(spec: SceneSpec) -> str:
    """Cache key of a scene: a hash of its canonical JSON."""
    return hashlib.sha256(spec.model_dump_json().encode()).hexdigest()


class _World(Protocol):
    """What the cache needs of a world: a lock to hold while using it, and ``close``."""

    lock: threading.Lock

    def close(self) -> None: ...


W = TypeVar("W", bound=_World)


class WorldLRU(Generic[W]):
    """Per-process LRU of pybullet worlds by key; evicted worlds are closed, and a forked child starts empty
    (pybullet clients do not survive a fork)."""

    def __init__(self, maxsize: int) -> None:
        self.maxsize = maxsize
        self._worlds: OrderedDict[str, W] = OrderedDict()
        self._lock = threading.Lock()
        self._pid = os.getpid()
        self.builds = 0

    def get_or_build(self, key: str, build: Callable[[], W]) -> W:
        """The world cached under ``key``, built with ``build`` on first use."""
        with self._lock:
            if self._pid != os.getpid():  # inherited through fork: pybullet clients do not survive it
                self._worlds.clear()
                self._pid = os.getpid()
            world = self._worlds.get(key)
            if world is not None:
                self._worlds.move_to_end(key)
                return world
            world = build()
            self.builds += 1
            self._worlds[key] = world
            while len(self._worlds) > self.maxsize:
                _, old = self._worlds.popitem(last=False)
                with old.lock:
                    old.close()
            return world

    def clear(self) -> None:
        """Close every cached world."""
        with self._lock:
            for world in self._worlds.values():
                with world.lock:
                    world.close()
            self._worlds.clear()

    def __len__(self) -> int:
        return len(self._worlds)


class WorldCache(WorldLRU[TwinWorld]):
    """Per-process LRU of :class:`TwinWorld` keyed by the scene spec's hash; evicted worlds are closed."""

    def __init__(self, maxsize: int = 4) -> None:
        super().__init__(maxsize)

    def get(self, spec: SceneSpec) -> TwinWorld:
        """The world of ``spec``, built on first use."""
        return self.get_or_build(scene_key(spec), lambda: TwinWorld(spec))


#: The process's world cache (each Celery worker process and the HTTP process has its own).
WORLDS = WorldCache()
