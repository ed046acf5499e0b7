"""Compatibility re-exports for importers outside the twin that still use the old ``services.twin.sampler``.

The sampler was split into modules named after what they do (see :mod:`services.twin`); import from those instead.
Nothing inside the twin imports this module. Kept only for: ``adaptpnp_cli/bench_twin.py``,
``tests/benchmarks/`` and ``tests/integration/test_stand_up.py``.
"""

from __future__ import annotations

from adaptpnp.geometry import heading_of
from services.twin.generators import generate
from services.twin.pipeline import InlineRunner, evaluate_all, sample
from services.twin.scene import current_poses
from services.twin.settle import TwinWorld
from services.twin.types import SampleEvaluation
from services.twin.validation import validate_request
from services.twin.world_cache import WorldCache

#: The old name of :class:`~services.twin.types.SampleEvaluation` (``adaptpnp_cli/bench_twin.py`` still uses it).
Evaluation = SampleEvaluation

__all__ = [
    "Evaluation",
    "InlineRunner",
    "SampleEvaluation",
    "TwinWorld",
    "WorldCache",
    "current_poses",
    "evaluate_all",
    "generate",
    "heading_of",
    "sample",
    "validate_request",
]
