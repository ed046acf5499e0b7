"""The twin's shared types: its error, the settle thresholds, a candidate placement and the results of evaluating
candidates (per chunk, on the wire between workers and the orchestrator, and merged for a whole request).

The bottom of the twin: it imports no other twin module.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

from pydantic import BaseModel, ConfigDict, Field

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.errors import http_status

# -- errors ---------------------------------------------------------------------------------------


class TwinError(Exception):
    """A sampling failure with a closed-set code, an HTTP status and a message that says what to do.

    The HTTP app maps it one to one onto :class:`services.common.http.ServiceError`.
    """

    def __init__(self, code: ErrorCode, message: str, status: int | None = None) -> None:
        super().__init__(message)
        self.code = code
        self.message = message
        self.status = status if status is not None else http_status(code)


# -- feasibility parameters -----------------------------------------------------------------------

#: Rejection reasons, in the order they are checked after settling (``interpenetrating`` before).
REJECTION_REASONS = ("interpenetrating", "fell_off", "unsettled", "outside_workspace", "toppled", "disturbed")


@dataclass(frozen=True)
class SettleParams:
    """Thresholds of settling and of the feasibility filter."""

    lin_tol: float = 0.005  #: m/s: every movable object slower than this ...
    ang_tol: float = math.radians(3.0)  #: rad/s: ... and turning slower than this ...
    window: int = 24  #: ... for this many consecutive steps (0.1 s) counts as settled
    max_steps: int = 480  #: step cap (2 s of simulated time); not settled by then: ``unsettled``
    penetration_m: float = 0.002  #: deeper overlap than this at placement: ``interpenetrating``
    topple_deg: float = 10.0  #: the body's up direction turned more than this: ``toppled``
    disturb_m: float = 0.01  #: another object moved more than this ...
    disturb_deg: float = 5.0  #: ... or turned more than this: ``disturbed``
    fall_check_every: int = 24  #: steps between checks for a candidate falling off the table
    lift_step_m: float = 0.005  #: a candidate overlapping a fixture is lifted along +z in steps of this ...
    lift_max_m: float = 0.10  #: ... up to this; still overlapping then: ``interpenetrating``
    contact_m: float = 0.002  #: a settled object this close to a fixture rests on/against it


DEFAULT_SETTLE = SettleParams()


# -- candidates -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Placement:
    """A candidate pose of the step's object, before simulation."""

    sample_id: int
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]


# -- outcomes: of a candidate, of a chunk (the wire format between workers and the orchestrator), of a request


class SettleOutcome(BaseModel):
    """What happened to one candidate: feasible with its settled pose, or rejected with a reason."""

    model_config = ConfigDict(extra="forbid")

    sample_id: int = Field(ge=0, description="Index of the candidate in the seeded stream.")
    reason: str | None = Field(default=None, description="Rejection reason; none when feasible.")
    pose: Pose | None = Field(default=None, description="Settled object pose, for feasible candidates.")
    steps: int = Field(default=0, ge=0, description="Physics steps simulated.")
    contacts: list[str] = Field(
        default_factory=list,
        description="Static fixtures (not the table) the settled object touches, sorted by name; empty when it "
        "rests on the table alone or was rejected.",
    )
    lift_m: float = Field(
        default=0.0, ge=0.0, description="How far the candidate was lifted along +z to clear a fixture before settling."
    )

    @property
    def feasible(self) -> bool:
        """Whether the candidate passed the feasibility filter."""
        return self.reason is None


class ChunkResult(BaseModel):
    """The outcomes of one chunk of sample ids, and who computed them."""

    model_config = ConfigDict(extra="forbid")

    outcomes: list[SettleOutcome] = Field(description="One outcome per sample id of the chunk, in request order.")
    pid: int = Field(description="Process id that evaluated the chunk.")
    elapsed_s: float = Field(description="Wall time of the chunk, seconds.")
    task_id: str | None = Field(default=None, description="Celery task id, when a worker ran the chunk.")
    hostname: str | None = Field(default=None, description="Celery worker node name, when a worker ran the chunk.")

    @property
    def rejected(self) -> dict[str, int]:
        """Rejected candidates by reason."""
        return dict(Counter(o.reason for o in self.outcomes if o.reason is not None))


@dataclass
class SampleEvaluation:
    """Merged outcomes of a whole request, one per sample id, in id order."""

    outcomes: list[SettleOutcome]
    chunks: list[ChunkResult] = field(default_factory=list)

    @property
    def feasible(self) -> list[SettleOutcome]:
        """Feasible outcomes, in id order."""
        return [o for o in self.outcomes if o.feasible]

    @property
    def rejected(self) -> dict[str, int]:
        """Rejected candidates by reason, in the order the filter checks them."""
        counts = Counter(o.reason for o in self.outcomes if o.reason is not None)
        return {r: counts[r] for r in (*REJECTION_REASONS, *sorted(counts)) if counts.get(r)}
