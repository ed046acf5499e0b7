"""End-effector pokes and the twin's parallel rollouts of poke sequences (the MPPI baseline's model).

A :class:`PokeAction` is one straight fingertip stroke at a fixed height: the closed fingertips, hand pointing down,
come down at ``start`` (clear of everything), move ``length`` metres along ``heading`` at the stroke speed, and
retract. The executor runs it as the ``poke`` primitive (its parameters travel in ``PlanStep.params``, see
:meth:`PokeAction.to_params`); the twin simulates sequences of them with a kinematic pusher body in a pybullet
world of the scene (``POST /v1/rollouts``). A :class:`RelativePoke` is the same stroke given relative to an object's
pose (the MPPI baseline's parameters); a rollout places it at the pose the earlier pokes of its sequence left the
object in (:meth:`RelativePoke.resolve`), as the executor's arm will once those pokes have been carried out.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

import numpy as np
from pydantic import Field

from adaptpnp.contracts.common import Contract, FiniteFloat, Pose
from adaptpnp.contracts.scene import SceneSpec
from adaptpnp.geometry import box_corners

#: The closed Panda fingers as a box: half extents along the stroke, across it and vertical, metres (the flat face
#: across the closing axis is 5.2 cm wide; the fingers' links span 6.1 cm up from their tips).
PUSHER_HALF_EXTENTS_M: tuple[float, float, float] = (0.014, 0.026, 0.0305)
#: The Panda hand above them, and the height of its lower face above the fingertips, metres: 21 cm across (along
#: the closing axis) and 10 cm tall as its collision geometry's bounding box, but only as thick along the stroke as
#: the fingers (the box's 7.2 cm over-predicted what the executor's rounded hand pushes: docs/baselines.md).
HAND_HALF_EXTENTS_M: tuple[float, float, float] = (0.014, 0.106, 0.05)
HAND_ABOVE_TIP_M = 0.0465
#: Fingertip speed during a stroke, m/s (the executor's push skill speed).
POKE_SPEED_MPS = 0.12
#: Longest stroke a poke may ask for, metres.
MAX_POKE_LENGTH_M = 0.3
#: Gap between the leading face and the object's footprint where a relative poke's stroke starts, metres.
APPROACH_GAP_M = 0.02
#: Lowest fingertip height above the table of a relative poke, metres (the arm's clearance plus a margin).
MIN_TIP_HEIGHT_M = 0.006


class PokeAction(Contract):
    """One straight fingertip stroke on the table, in the world frame."""

    start: tuple[FiniteFloat, FiniteFloat] = Field(
        description="Where the fingertips come down (x, y), metres; it must be clear of every body."
    )
    heading: FiniteFloat = Field(description="Direction of the stroke: yaw of the motion in the xy plane, radians.")
    length: Annotated[float, Field(gt=0.0, le=MAX_POKE_LENGTH_M)] = Field(
        description="Distance the fingertips travel from start, metres."
    )
    tip_z: FiniteFloat = Field(description="World height of the fingertip bottoms during the stroke, metres.")

    def end(self) -> tuple[float, float]:
        """Where the stroke stops (x, y)."""
        return (
            self.start[0] + self.length * math.cos(self.heading),
            self.start[1] + self.length * math.sin(self.heading),
        )

    def to_params(self) -> dict[str, float]:
        """The action as a ``poke`` plan step's ``params`` (floats only, as ``PlanStep.params`` carries)."""
        return {
            "x": float(self.start[0]),
            "y": float(self.start[1]),
            "heading": float(self.heading),
            "length": float(self.length),
            "tip_z": float(self.tip_z),
        }

    @classmethod
    def from_params(cls, params: dict[str, Any]) -> PokeAction:
        """Parse a ``poke`` step's ``params``; raises ``ValueError`` naming what is missing or wrong."""
        missing = [k for k in ("x", "y", "heading", "length", "tip_z") if k not in params]
        if missing:
            raise ValueError(f"a poke step needs params x, y, heading, length and tip_z; missing {', '.join(missing)}")
        return cls(
            start=(float(params["x"]), float(params["y"])),
            heading=float(params["heading"]),
            length=float(params["length"]),
            tip_z=float(params["tip_z"]),
        )


class RelativePoke(Contract):
    """One stroke relative to an object's pose: it starts behind the object's footprint and pushes into it."""

    object: str = Field(description="The movable object whose current pose the stroke is placed against.")
    heading: FiniteFloat = Field(description="Direction of the stroke: yaw of the motion in the xy plane, radians.")
    offset: Annotated[float, Field(ge=-1.0, le=1.0)] = Field(
        description="Where the stroke line passes the object's centre, across the heading, as a fraction of the "
        "footprint's half width (positive: to the left of the motion)."
    )
    depth: Annotated[float, Field(gt=0.0, le=0.25)] = Field(
        description="Stroke travel beyond the footprint's back (first contact), metres."
    )
    height: Annotated[float, Field(ge=0.0, le=1.0)] = Field(
        description="Fingertip height as a fraction of the object's current vertical extent above its lowest point "
        "(at least the table top plus 6 mm)."
    )

    def resolve(self, scene: SceneSpec, poses: dict[str, Pose]) -> PokeAction:
        """The world-frame stroke at the object's pose in ``poses`` (its scene pose when missing).

        The stroke starts with its leading face :data:`APPROACH_GAP_M` behind the footprint: the fingers', or the
        hand's (:data:`HAND_HALF_EXTENTS_M` along the stroke) when the hand comes down beside a taller object.
        """
        spec = scene.object(self.object)
        pose = poses.get(self.object, spec.pose)
        corners = box_corners(pose.position, pose.orientation, spec.size)
        c = np.asarray(pose.position[:2], dtype=float)
        u = np.array([math.cos(self.heading), math.sin(self.heading)])
        n = np.array([-u[1], u[0]])
        rel = corners[:, :2] - c
        back = float((rel @ -u).max())
        half_width = float(np.abs(rel @ n).max())
        low, high = float(corners[:, 2].min()), float(corners[:, 2].max())
        tip = max(scene.table.height + MIN_TIP_HEIGHT_M, low + self.height * (high - low))
        lead = HAND_HALF_EXTENTS_M[0] if tip + HAND_ABOVE_TIP_M < high else PUSHER_HALF_EXTENTS_M[0]
        start = c + n * self.offset * half_width - u * (back + APPROACH_GAP_M + lead)
        length = APPROACH_GAP_M + self.depth + lead - PUSHER_HALF_EXTENTS_M[0]
        return PokeAction(start=(float(start[0]), float(start[1])), heading=self.heading, length=length, tip_z=tip)


class RolloutRequest(Contract):
    """Simulate sequences of pokes from the current object poses, each sequence from the same start state."""

    scene: SceneSpec = Field(description="The scene (its fixtures and objects); poses below override its objects'.")
    object_poses: dict[str, Pose] = Field(
        default_factory=dict, description="Current pose of each movable object; missing ones start at the scene's."
    )
    sequences: list[Annotated[list[PokeAction | RelativePoke], Field(min_length=1, max_length=8)]] = Field(
        min_length=1,
        max_length=1024,
        description="Poke sequences to roll out, each from the current poses; a relative poke is placed at the pose "
        "its object is in when the poke starts (after the sequence's earlier pokes).",
    )
    chunk_size: Annotated[int, Field(ge=1, le=1024)] = Field(
        default=8, description="Sequences per unit of work (one Celery task in celery mode)."
    )
    speed_mps: Annotated[float, Field(gt=0.0, le=0.5)] = Field(
        default=POKE_SPEED_MPS, description="Fingertip speed during a stroke, m/s."
    )
    settle_s: Annotated[float, Field(ge=0.0, le=5.0)] = Field(
        default=0.4,
        description="Simulated seconds after each stroke (pusher withdrawn) for the objects to come to rest.",
    )
    pusher_half_extents: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        default=PUSHER_HALF_EXTENTS_M,
        description="Half extents of the fingers' box (bottom at the fingertips) along the stroke, across it and "
        "vertically, metres.",
    )
    hand_half_extents: tuple[FiniteFloat, FiniteFloat, FiniteFloat] | None = Field(
        default=HAND_HALF_EXTENTS_M,
        description="Half extents of the hand's box above the fingers, metres; null: fingers only.",
    )
    hand_above_tip_m: Annotated[float, Field(ge=0.0, le=0.5)] = Field(
        default=HAND_ABOVE_TIP_M, description="Height of the hand's lower face above the fingertips, metres."
    )


class RolloutOutcome(Contract):
    """What one sequence did in the twin."""

    sequence_id: Annotated[int, Field(ge=0)] = Field(description="Index of the sequence in the request.")
    poses: list[dict[str, Pose]] = Field(description="Every movable object's pose after each poke, in order.")
    blocked: list[bool] = Field(
        description="Per poke: the fingertips could not come down at its start (something there); nothing moved."
    )
    actions: list[PokeAction] = Field(
        default_factory=list, description="Per poke: the world-frame stroke simulated (a relative poke resolved)."
    )


class RolloutResult(Contract):
    """Every sequence's outcome, in request order."""

    outcomes: list[RolloutOutcome] = Field(description="One outcome per sequence, in request order.")
    chunks: int = Field(description="Units of work the sequences were cut into.")
    workers: list[int] = Field(default_factory=list, description="Process ids that simulated the chunks.")
    sim_elapsed_s: FiniteFloat = Field(default=0.0, description="Seconds spent simulating, summed over the chunks.")
    elapsed_s: FiniteFloat = Field(default=0.0, description="Wall time of the request in the twin, seconds.")
