"""Compatibility alias: the episode loop now lives in :mod:`services.gateway.jobs`.

Only ``back_project`` is still imported from here (by ``tests/twin/test_fixture_subgoals.py``); it is
:func:`adaptpnp.camera.back_project`. Remove this module once that importer uses the camera module.
"""

from __future__ import annotations

from adaptpnp.camera import back_project

__all__ = ["back_project"]
