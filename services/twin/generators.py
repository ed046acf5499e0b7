"""Candidate generation: the sampler of each primitive that needs a sub-goal pose, and the dispatch to it.

Candidate ``k`` is drawn from its own generator seeded by ``(seed, k)``
(:func:`services.twin.candidates.candidate_rng`), so a candidate is the same whichever chunk evaluates it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from adaptpnp.contracts.plan import Primitive
from adaptpnp.contracts.twin import SampleRequest
from services.twin.fixtures import generate_against, place_fixture
from services.twin.moveto_sampler import generate_moveto
from services.twin.rotate_sampler import generate_rotate
from services.twin.se2_sampler import generate_se2
from services.twin.types import Placement
from services.twin.validation import validate_request


def generate_push(request: SampleRequest, sample_ids: Sequence[int]) -> list[Placement]:
    """Push candidates: resting on the faces of the fixture the step's place names
    (:func:`services.twin.fixtures.generate_against`), else (x, y, yaw) on the table (:func:`generate_se2`)."""
    fixture = place_fixture(request)
    if fixture is not None:
        placed = generate_against(request, sample_ids, fixture)
        if placed is not None:
            return placed
    return generate_se2(request, sample_ids)


#: The candidate generator of each primitive that needs a sub-goal pose (``adaptpnp.contracts.plan.NEEDS_SUBGOAL``).
GENERATORS: dict[Primitive, Callable[[SampleRequest, Sequence[int]], list[Placement]]] = {
    Primitive.push: generate_push,
    Primitive.rotate: generate_rotate,
    Primitive.moveto: generate_moveto,
}


def generate(request: SampleRequest, sample_ids: Sequence[int]) -> list[Placement]:
    """The candidate placements of ``sample_ids`` for the request's primitive."""
    gen = GENERATORS.get(request.step.primitive)
    if gen is None:
        validate_request(request)  # raises the "not supported" error
    assert gen is not None
    return gen(request, sample_ids)
