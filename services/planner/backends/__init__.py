"""Planner backends and the factory that picks one from the settings."""

from __future__ import annotations

from services.planner.base import PlannerBackend, PlannerError
from services.planner.settings import PlannerSettings


def make_backend(settings: PlannerSettings) -> PlannerBackend:
    """The backend ``settings.backend`` names: ``offline`` (no network), ``openai`` or ``oracle`` (benchmarks)."""
    if settings.backend == "oracle":
        from services.planner.backends.oracle import OracleBackend

        return OracleBackend()
    if settings.backend == "openai":
        from services.planner.backends.openai import OpenAIBackend

        return OpenAIBackend(settings)
    from services.planner.offline.backend import OfflineBackend

    return OfflineBackend()


__all__ = ["PlannerBackend", "PlannerError", "make_backend"]
