"""The per-process cache of the twin's pybullet worlds, one per scene."""

from __future__ import annotations

import hashlib
import os
import threading
from collections import OrderedDict

from adaptpnp.contracts.scene import SceneSpec
from services.twin.settle import TwinWorld


def scene_key(spec: SceneSpec) -> str:
    """Cache key of a scene: a hash of its canonical JSON."""
    return hashlib.sha256(spec.model_dump_json().encode()).hexdigest()


class WorldCache:
    """Per-process LRU of :class:`TwinWorld` keyed by the scene spec's hash; evicted worlds are closed."""

    def __init__(self, maxsize: int = 4) -> None:
        self.maxsize = maxsize
        self._worlds: OrderedDict[str, TwinWorld] = OrderedDict()
        self._lock = threading.Lock()
        self._pid = os.getpid()
        self.builds = 0

    def get(self, spec: SceneSpec) -> TwinWorld:
        """The world of ``spec``, built on first use."""
        key = scene_key(spec)
        with self._lock:
            if self._pid != os.getpid():  # inherited through fork: pybullet clients do not survive it
                self._worlds.clear()
                self._pid = os.getpid()
            world = self._worlds.get(key)
            if world is not None:
                self._worlds.move_to_end(key)
                return world
            world = TwinWorld(spec)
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


#: The process's world cache (each Celery worker process and the HTTP process has its own).
WORLDS = WorldCache()
