"""The executor's episodes, step requests and execution feedback."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from adaptpnp.contracts.common import Contract, ErrorInfo, FiniteFloat, Pose
from adaptpnp.contracts.observation import HeldObject, SceneDescription
from adaptpnp.contracts.plan import PlanStep
from adaptpnp.contracts.scene import SceneSpec


class EpisodeCreate(Contract):
    """Start an episode: build the scene with the arm. Creating an existing id is a no-op returning it."""

    episode_id: str = Field(pattern=r"^[A-Za-z0-9_.:-]{1,128}$", description="Caller-chosen id (the task id).")
    scene: SceneSpec = Field(description="The scene to build.")
    seed: int = Field(
        default=0, ge=0, le=2**31 - 1, strict=True, description="Seed for any randomness in the episode (0..2^31-1)."
    )


class EpisodeInfo(Contract):
    """An episode as the executor keeps it."""

    episode_id: str = Field(description="Episode id.")
    steps_executed: int = Field(description="Steps executed so far.")
    sim_time_s: FiniteFloat = Field(description="Simulated time, seconds.")


class EpisodeState(Contract):
    """An episode's state without images: poses, the grasp and the structured description (nothing is rendered)."""

    episode_id: str = Field(description="Episode id.")
    steps_executed: int = Field(description="Steps executed so far.")
    sim_time_s: FiniteFloat = Field(description="Simulated time, seconds.")
    object_poses: dict[str, Pose] = Field(description="Current pose of every movable object.")
    held: HeldObject | None = Field(
        default=None, description="The object in the gripper and its grasp transform; none when the hand is empty."
    )
    description: SceneDescription = Field(description="Structured scene description, as in an observation.")


class EpisodeLease(Contract):
    """A live episode and how long it has been idle."""

    episode_id: str = Field(description="Episode id (the task id).")
    idle_s: float = Field(description="Seconds since its last create, observe or step.")


class EpisodeLeases(Contract):
    """The executor's live episodes, least recently used first."""

    episodes: list[EpisodeLease] = Field(description="Live episodes.")
    max_episodes: int = Field(description="Slots (EXECUTOR_MAX_EPISODES).")
    lease_s: float | None = Field(description="Seconds an idle episode stays reserved for its task.")


class StepRequest(Contract):
    """Execute one plan step, driving the object to the sub-goal pose."""

    step_id: str = Field(
        pattern=r"^[A-Za-z0-9_.:-]{1,128}$",
        description="Idempotency key (the execute job id): a repeated id returns the stored feedback, nothing moves.",
    )
    step: PlanStep = Field(description="The primitive and its discrete parameters.")
    subgoal: Pose | None = Field(default=None, description="Sub-goal object pose from the twin (none for release).")
    position_tolerance_m: Annotated[float, Field(gt=0, le=0.5)] = Field(
        default=0.015, description="The skill stops when the object is this close to the sub-goal, metres."
    )
    orientation_tolerance_deg: Annotated[float, Field(gt=0, le=180)] = Field(
        default=5.0, description="The skill stops when the heading error is under this, degrees."
    )
    time_budget_s: Annotated[float, Field(gt=0, le=600)] = Field(
        default=120.0, description="Simulated-time budget of the skill, seconds."
    )


class MotionFrame(Contract):
    """One sample of a step's motion: the arm's joints and every movable object's pose."""

    t: FiniteFloat = Field(description="Simulated seconds since the step started.")
    joints: list[FiniteFloat] = Field(
        description="Joint angles (radians) or finger positions (metres), in the order of the recording's "
        "joint_indices."
    )
    objects: dict[str, list[FiniteFloat]] = Field(
        description="Pose of each movable object: [x, y, z] in metres (world frame) then the unit quaternion "
        "[x, y, z, w]."
    )


class MotionRecording(Contract):
    """A step's motion sampled at a modest rate, enough to replay it (not to re-simulate it)."""

    rate_hz: FiniteFloat = Field(description="Samples per simulated second.")
    joint_indices: list[int] = Field(description="pybullet joint indices of the Panda URDF the joints fill.")
    frames: list[MotionFrame] = Field(default_factory=list, description="Samples in time order.")


class ExecutionFeedback(Contract):
    """What a step did: success, or a closed-set error code with a message."""

    step_id: str = Field(description="The request's idempotency key.")
    success: bool = Field(description="Whether the step reached its sub-goal.")
    error: ErrorInfo | None = Field(default=None, description="Why not, when it failed.")
    object_poses: dict[str, Pose] = Field(description="Object poses after the step.")
    position_error_m: FiniteFloat | None = Field(default=None, description="Distance to the sub-goal after the step.")
    orientation_error_deg: FiniteFloat | None = Field(
        default=None, description="Symmetry-aware orientation error to the sub-goal after the step, degrees."
    )
    actions: int = Field(default=0, description="Low-level actions (e.g. pushes) the skill made.")
    sim_time_s: FiniteFloat = Field(default=0.0, description="Simulated time the step took, seconds.")
    log: list[str] = Field(default_factory=list, description="Short progress lines from the skill.")
    motion: MotionRecording | None = Field(
        default=None,
        description="The step's recorded motion (arm joints and object poses at EXECUTOR_RECORD_HZ), for replays; "
        "null when recording is off.",
    )
