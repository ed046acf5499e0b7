"""Where the offline backend used to live: it is now the package :mod:`services.planner.offline`.

Kept for importers outside the planner service (tests of the gateway and the twin import
``OfflineBackend``, ``offline_ground`` and ``EDGE_INSET_M`` from here); code in the planner imports
the modules of :mod:`services.planner.offline` directly.
"""

from __future__ import annotations

from services.planner.offline.backend import OfflineBackend
from services.planner.offline.grounding import EDGE_INSET_M, offline_ground

__all__ = ["EDGE_INSET_M", "OfflineBackend", "offline_ground"]
