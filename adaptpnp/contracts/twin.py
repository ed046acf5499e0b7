"""The digital twin's sampling requests and results."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from adaptpnp.contracts.common import Contract, EncodedImage, FiniteFloat, Pose
from adaptpnp.contracts.plan import PlanStep
from adaptpnp.contracts.scene import SceneSpec


class SampleRequest(Contract):
    """Sample sub-goal poses for one plan step around an anchor point."""

    scene: SceneSpec = Field(description="The scene to rehearse in (the twin builds it without the arm).")
    object_poses: dict[str, Pose] = Field(
        default_factory=dict,
        description="Current poses of movable objects; objects not listed stay at the spec's pose.",
    )
    step: PlanStep = Field(description="The step to sample a sub-goal for.")
    next_step: PlanStep | None = Field(
        default=None,
        description="The step after this one, if any; ranking favours candidates that suit it (e.g. an overhang "
        "before a grasp).",
    )
    anchor: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(description="World point to sample around, metres.")
    anchor_yaw: FiniteFloat | None = Field(
        default=None, description="Heading to sample around, radians; default: the object's current heading."
    )
    anchor_pose: Pose | None = Field(
        default=None,
        description="For a moveto whose place is a pose (the task's target): that pose. The candidates then rest on "
        "the face it rests on (its heading is still sampled around anchor_yaw), not on the held object's current "
        "face; default: the current face, or the most stable faces when the held object rests on none.",
    )
    held_in_hand: Pose | None = Field(
        default=None,
        description="For a moveto of a held object: its pose in the hand's frame (the observation's held.in_hand). "
        "Reachability is then checked for the hand pose that puts the object at each candidate; default: an "
        "estimated top-down hold.",
    )
    position_radius_m: Annotated[float, Field(ge=0.0, le=0.5)] = Field(
        default=0.02, description="Radius of the disc sampled around the anchor, metres."
    )
    yaw_range_rad: Annotated[float, Field(ge=0.0, le=3.1416)] = Field(
        default=0.35, description="Half-width of the heading interval sampled, radians."
    )
    n_candidates: Annotated[int, Field(ge=1, le=4096)] = Field(default=64, description="Candidates to simulate.")
    top_k: Annotated[int, Field(ge=1, le=8)] = Field(default=4, description="Candidates to rank, render and return.")
    chunk_size: Annotated[int, Field(ge=1, le=4096)] = Field(
        default=32, description="Candidates per worker task when fanned out over Celery."
    )
    render: bool = Field(default=True, description="Render visual prompts for the returned candidates.")
    seed: int = Field(default=0, description="Seed of the candidate sampler; same seed, same candidates.")


class Candidate(Contract):
    """One settled, feasible sub-goal candidate."""

    index: Annotated[int, Field(ge=0)] = Field(description="Rank (0 is best); the number on its visual prompt.")
    sample_id: Annotated[int, Field(ge=0)] = Field(description="Index of the sample in the seeded stream.")
    pose: Pose = Field(description="Settled object pose.")
    score: FiniteFloat = Field(description="Ranking score, higher is better.")
    scores: dict[str, FiniteFloat] = Field(default_factory=dict, description="Score terms the ranking combined.")
    tool_pose: Pose | None = Field(
        default=None,
        description="At a tool step (a push with params.tool): the tool's settled pose at this sub-goal, its working "
        "face just behind the object along the push; none for other steps, and for candidates the ranking did not "
        "place the tool for.",
    )
    image: EncodedImage | None = Field(
        default=None, description="Visual prompt: the candidate drawn translucent, numbered."
    )


class SampleResult(Contract):
    """Ranked feasible candidates and what was rejected."""

    candidates: list[Candidate] = Field(description="Top candidates, best first.")
    n_sampled: int = Field(description="Candidates simulated.")
    n_feasible: int = Field(description="Candidates that passed the feasibility filter.")
    rejected: dict[str, int] = Field(default_factory=dict, description="Rejected candidates by reason.")
    elapsed_s: FiniteFloat = Field(description="Wall time of the sampling job, seconds.")
    chunks: int = Field(default=1, description="Worker tasks the job was split into.")
