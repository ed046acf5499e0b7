"""Fixtures of the gateway tests (the scripted fakes live in ``gateway_fakes``)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import pytest
from gateway_fakes import Harness, make_scene

from adaptpnp.contracts import SceneSpec


@pytest.fixture
def harness_factory(tmp_path: Any) -> Iterator[Callable[..., Harness]]:
    made: list[Harness] = []

    def make(scene: SceneSpec | None = None, **kwargs: Any) -> Harness:
        h = Harness(tmp_path / f"h{len(made)}", scene or make_scene(), **kwargs)
        made.append(h)
        return h

    yield make
    for h in made:
        h.http.close()
