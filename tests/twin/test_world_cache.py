"""The per-process world cache (services/twin/world_cache.py)."""

from __future__ import annotations

from twin_factories import box_scene

from services.twin.world_cache import WorldCache


def test_worlds_are_reused_per_scene_and_evicted_least_recently_used() -> None:
    cache = WorldCache(maxsize=2)
    a, b, c = box_scene(0), box_scene(1), box_scene(2)
    wa = cache.get(a)
    assert cache.get(a) is wa and cache.builds == 1
    cache.get(b)
    cache.get(c)  # evicts a
    assert len(cache) == 2 and wa.client == -1
    assert cache.get(a) is not wa and cache.builds == 4
    cache.clear()
    assert len(cache) == 0
