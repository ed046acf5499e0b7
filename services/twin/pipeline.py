"""The sampling pipeline of one :class:`~adaptpnp.contracts.twin.SampleRequest`: generate, settle, filter, merge,
rank, render.

1. **Validate** the request (:func:`services.twin.validation.validate_request`): the step's primitive needs a
   sub-goal pose, its object is a movable object of the scene, the anchor lies on a support under it (the
   table top or a fixture's top). ``grasp`` and ``release`` need no sub-goal pose and fail with
   ``invalid_request``.
2. **Generate** candidate placements (:func:`services.twin.generators.generate`): per primitive, the SE(2)
   sampler (push), the placements against a fixture the step's ``place`` names (push), the rotate sampler and the
   moveto sampler. Candidate ``k`` depends on ``(seed, k)`` only, never on the chunk that evaluates it.
3. **Settle and filter** chunks of sample ids (:func:`evaluate_chunk`, the unit of work of a Celery worker):
   each candidate is simulated in the process's cached world of the scene until it rests, then kept or rejected
   with one reason (:mod:`services.twin.settle`).
4. **Merge** the chunk results (:func:`merge`), checking every sample id was evaluated exactly once.
5. **Rank** the feasible ones (:func:`services.twin.ranking.rank`, :func:`services.twin.ranking.select_top`) and
   **render** the top ``k`` as visual prompts (:func:`services.twin.visual_prompts.render_prompts`).

A :class:`Runner` runs the chunks: :class:`InlineRunner` in this process, ``services.twin.worker.CeleryRunner``
on Celery workers. A candidate's outcome is the same whichever runs it and however the request is chunked
(see :mod:`services.twin.settle`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from typing import Protocol

from adaptpnp.contracts.common import ErrorCode
from adaptpnp.contracts.twin import SampleRequest, SampleResult
from services.common.metrics import TWIN_CANDIDATES, TWIN_SAMPLE_SECONDS
from services.twin.generators import generate
from services.twin.ranking import rank, select_top
from services.twin.scene import current_poses
from services.twin.types import DEFAULT_SETTLE, ChunkResult, SampleEvaluation, SettleOutcome, SettleParams, TwinError
from services.twin.validation import validate_request
from services.twin.visual_prompts import render_prompts
from services.twin.world_cache import WORLDS, WorldCache

# -- chunk evaluation -----------------------------------------------------------------------------


def evaluate_chunk(
    request: SampleRequest,
    sample_ids: Sequence[int],
    *,
    cache: WorldCache | None = None,
    params: SettleParams = DEFAULT_SETTLE,
) -> ChunkResult:
    """Simulate the candidates ``sample_ids`` of a request and classify each (the unit of work of a worker)."""
    t0 = time.perf_counter()
    obj = validate_request(request)
    placements = generate(request, sample_ids)
    current = current_poses(request)
    world = (cache if cache is not None else WORLDS).get(request.scene)
    with world.lock:
        outcomes = [world.evaluate(obj.name, pl, current, params) for pl in placements]
    return ChunkResult(outcomes=outcomes, pid=os.getpid(), elapsed_s=time.perf_counter() - t0)


# -- runners, merging, orchestration --------------------------------------------------------------


class Runner(Protocol):
    """Runs chunks of a request somewhere and returns one :class:`ChunkResult` per chunk, in order."""

    def run(self, request: SampleRequest, chunks: list[list[int]]) -> list[ChunkResult]:
        """Evaluate every chunk."""
        ...


class InlineRunner:
    """Evaluates the chunks one after the other in this process (the embedded default).

    Each result goes through the same JSON round trip as a Celery result, so both runners hand
    :func:`merge` identical data.
    """

    def __init__(self, cache: WorldCache | None = None) -> None:
        self.cache = cache

    def run(self, request: SampleRequest, chunks: list[list[int]]) -> list[ChunkResult]:
        """Evaluate every chunk in process."""
        out = []
        for ids in chunks:
            result = evaluate_chunk(request, ids, cache=self.cache)
            out.append(ChunkResult.model_validate_json(result.model_dump_json()))
        return out


def make_chunks(n: int, size: int) -> list[list[int]]:
    """Sample ids ``0..n-1`` cut into consecutive chunks of at most ``size``."""
    return [list(range(i, min(i + size, n))) for i in range(0, n, size)]


def merge(request: SampleRequest, results: Sequence[ChunkResult]) -> SampleEvaluation:
    """Merge chunk results, checking that every sample id was evaluated exactly once."""
    seen: dict[int, SettleOutcome] = {}
    dupes: set[int] = set()
    for result in results:
        for o in result.outcomes:
            if o.sample_id in seen:
                dupes.add(o.sample_id)
            seen[o.sample_id] = o
    expected = set(range(request.n_candidates))
    missing = sorted(expected - set(seen))
    extra = sorted(set(seen) - expected)
    if dupes or missing or extra:
        raise TwinError(
            ErrorCode.internal_error,
            f"chunk results do not cover the {request.n_candidates} sample ids exactly once "
            f"(duplicated: {sorted(dupes)[:10]}, missing: {missing[:10]}, unexpected: {extra[:10]})",
        )
    return SampleEvaluation(outcomes=[seen[k] for k in range(request.n_candidates)], chunks=list(results))


def evaluate_all(request: SampleRequest, runner: Runner | None = None) -> SampleEvaluation:
    """Validate, chunk, run and merge: every candidate of a request evaluated once."""
    validate_request(request)
    chunks = make_chunks(request.n_candidates, request.chunk_size)
    started = time.perf_counter()
    results = (runner or InlineRunner()).run(request, chunks)
    if len(results) != len(chunks):
        raise TwinError(
            ErrorCode.internal_error, f"the runner returned {len(results)} chunk results for {len(chunks)} chunks"
        )
    evaluation = merge(request, results)
    primitive = request.step.primitive.value
    TWIN_CANDIDATES.labels(primitive).inc(len(evaluation.outcomes))
    TWIN_SAMPLE_SECONDS.labels(primitive).inc(time.perf_counter() - started)
    return evaluation


def no_feasible_message(request: SampleRequest, evaluation: SampleEvaluation) -> str:
    """Why no candidate survived, with the rejection counts and what to try."""
    ax, ay, az = request.anchor
    counts = ", ".join(f"{reason}: {n}" for reason, n in evaluation.rejected.items())
    return (
        f"none of the {request.n_candidates} {request.step.primitive.value} candidates for "
        f"{request.step.object!r} around ({ax:.3f}, {ay:.3f}, {az:.3f}) is feasible (rejected {counts}); "
        "choose another anchor, widen position_radius_m or yaw_range_rad, or sample more candidates"
    )


def sample(request: SampleRequest, runner: Runner | None = None, *, cache: WorldCache | None = None) -> SampleResult:
    """Sub-goal candidates of one plan step: feasible, settled, ranked, the top ``k`` rendered.

    Raises :class:`TwinError`: ``invalid_request`` for a bad request, ``no_feasible_subgoal`` when
    every candidate was rejected (the message carries the counts), ``timeout`` /
    ``service_unavailable`` / ``internal_error`` from the runner.
    """
    t0 = time.perf_counter()
    evaluation = evaluate_all(request, runner)
    return finish(request, evaluation, cache=cache, started=t0)


def finish(
    request: SampleRequest,
    evaluation: SampleEvaluation,
    *,
    cache: WorldCache | None = None,
    started: float | None = None,
) -> SampleResult:
    """Rank the merged outcomes of a request, render the top ``k`` and build the result.

    ``started`` is the ``time.perf_counter()`` at which the job began (for ``elapsed_s``).
    """
    t0 = started if started is not None else time.perf_counter()
    feasible = evaluation.feasible
    if not feasible:
        raise TwinError(ErrorCode.no_feasible_subgoal, no_feasible_message(request, evaluation))
    top = select_top(request, rank(request, feasible, cache=cache), request.top_k)
    candidates = [c.to_contract(i) for i, c in enumerate(top)]
    if request.render:
        images = render_prompts(request, candidates, cache=cache)
        candidates = [c.model_copy(update={"image": img}) for c, img in zip(candidates, images, strict=True)]
    return SampleResult(
        candidates=candidates,
        n_sampled=len(evaluation.outcomes),
        n_feasible=len(feasible),
        rejected=evaluation.rejected,
        elapsed_s=time.perf_counter() - t0,
        chunks=len(evaluation.chunks),
    )
