"""The offline backend: the rule-based task planner, reflector, selector and grounding behind one object.

It composes the modules of :mod:`services.planner.offline` and holds no logic of its own: each method
answers with the module of its concept, under the backend's name.
"""

from __future__ import annotations

from adaptpnp.contracts import PlanRequest, PlanResponse, ReflectRequest, ReflectResponse, SelectRequest, SelectResponse
from adaptpnp.contracts.grounding import GroundRequest, GroundResponse
from services.planner.offline import reflector, selector, task_planner
from services.planner.offline.grounding import offline_ground


class OfflineBackend:
    """Deterministic planner, reflector, selector and grounding over the scene description (no network)."""

    name = "offline"

    def plan(self, request: PlanRequest) -> PlanResponse:
        """The next plan skeleton (:func:`services.planner.offline.task_planner.plan`)."""
        return task_planner.plan(request, backend=self.name)

    def reflect(self, request: ReflectRequest) -> ReflectResponse:
        """The cause of a failed step and advice (:func:`services.planner.offline.reflector.reflect`)."""
        return reflector.reflect(request, backend=self.name)

    def ground(self, request: GroundRequest) -> GroundResponse:
        """Region reasoning over the scene description, then the region's anchor projected into the image."""
        return offline_ground(request, backend=self.name)

    def select(self, request: SelectRequest) -> SelectResponse:
        """The candidate to execute (:func:`services.planner.offline.selector.select`)."""
        return selector.select(request, backend=self.name)
