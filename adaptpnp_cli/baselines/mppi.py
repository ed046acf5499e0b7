"""The MPC row of the paper's Table II, measured here: MPPI over end-effector pokes with the twin as its model.

Model Predictive Path Integral control (Williams et al. 2017) over short horizons of pokes
(:class:`~adaptpnp.contracts.rollouts.PokeAction`): each control step samples ``samples`` sequences of ``horizon``
pokes around the current nominal sequence, rolls all of them out in pybullet worlds of the scene
(``POST /v1/rollouts`` of the twin: in process, or fanned out in chunks over the twin's Celery workers as the
sub-goal sampler's candidates are), scores each by the target object's 6D pose error after every poke, averages
the samples with weights ``exp(-(cost - min cost) / temperature)`` into the new nominal sequence, executes its first
poke on the executor's arm (``poke`` primitive), shifts the sequence by one and replans from the observed poses.
No task knowledge and no grasp: the controller sees only the scene, the poses and the target pose (the cost).

A poke is parameterised relative to the target object's observed pose, so the same parameters mean the same
contact wherever the object went: ``heading`` (direction of the stroke, world yaw), ``offset`` (where the stroke
line passes the object's centre, across the heading, as a fraction of the footprint's half width), ``depth``
(stroke travel beyond first contact, metres) and ``height`` (fingertip height as a fraction of the object's
current height); it travels to the twin as a :class:`~adaptpnp.contracts.rollouts.RelativePoke`, which the rollout
places at the pose the sequence's earlier pokes left the object in (where the executor will carry it out once the
nominal sequence has been shifted), and the executed one is resolved at the observed pose. The stroke starts with
its leading face 2 cm behind the footprint: the fingers', or the hand's when the hand comes down beside a tall object.

The cost of a sequence is ``sum_t c(x_t) + c(x_H)`` with ``c = position error / position tolerance + orientation
error / orientation tolerance`` (symmetry-aware; a region target: distance outside the region / 3 cm), plus
:data:`FELL_COST` for an object below the table top, :data:`BLOCKED_COST` per blocked poke and
:data:`UNREACHABLE_COST` per poke the arm cannot reach (the Panda's reach from its shoulder: the arm's one
constraint the pusher-only model leaves out; the rollout itself moves the objects as if it could).
An episode ends at success (3 cm / 10 degrees, the benchmark's criterion), after ``step_budget`` executed pokes,
or when ``time_budget_s`` of wall time is spent (the episode is then judged where it stands).
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field
from typing import Annotated, Any

import numpy as np
from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from adaptpnp.contracts import EpisodeCreate, PlanStep, Pose, SceneSpec, StepRequest
from adaptpnp.contracts.rollouts import (
    PokeAction,
    RelativePoke,
    RolloutRequest,
    RolloutResult,
)
from adaptpnp.contracts.scene import orientation_error_deg, position_error_m
from adaptpnp.geometry import box_corners
from adaptpnp.panda import FINGERTIP_BELOW_TCP_M, MAX_REACH_M, SHOULDER_HEIGHT_M

#: Cost of an object that fell below the table top, and of a blocked poke (in tolerance units).
FELL_COST = 100.0
BLOCKED_COST = 1.0
#: Cost of a poke the arm cannot reach (its start or end beyond :data:`REACH_MARGIN` of the Panda's reach).
UNREACHABLE_COST = 5.0
REACH_MARGIN = 0.97
#: Parameter bounds: offset (fraction of the half width), depth (m), height (fraction of the object's height).
OFFSET_BOUNDS = (-0.9, 0.9)
HEIGHT_BOUNDS = (0.1, 0.9)
MIN_DEPTH_M = 0.005


class MPPISettings(BaseSettings):
    """The MPPI baseline (``adaptpnp bench --method mppi``). Every field can be set as ``MPPI_<NAME>``."""

    model_config = SettingsConfigDict(env_prefix="MPPI_", extra="ignore")

    horizon: Annotated[int, Field(ge=1, le=8)] = Field(default=2, description="Pokes per sampled sequence.")
    samples: Annotated[int, Field(ge=2, le=1024)] = Field(
        default=32, description="Sequences sampled and rolled out per control step."
    )
    temperature: Annotated[float, Field(gt=0)] = Field(
        default=0.5, description="MPPI temperature (lambda), in cost units (one tolerance of error = 1)."
    )
    step_budget: Annotated[int, Field(ge=1, le=1000)] = Field(
        default=25, description="Pokes executed on the arm per episode at most."
    )
    time_budget_s: Annotated[float, Field(gt=0)] = Field(
        default=60.0, description="Wall-time budget of one episode, seconds: no new control step starts after it."
    )
    iterations: Annotated[int, Field(ge=1, le=10)] = Field(
        default=1, description="MPPI updates (sample, roll out, reweight) before each executed poke."
    )
    chunk_size: Annotated[int, Field(ge=1, le=1024)] = Field(
        default=8, description="Sequences per rollout chunk (one Celery task when the twin runs in celery mode)."
    )
    max_depth_m: Annotated[float, Field(gt=0, le=0.25)] = Field(
        default=0.08, description="Longest stroke beyond first contact, metres."
    )
    noise_heading_rad: Annotated[float, Field(gt=0)] = Field(
        default=0.6, description="Standard deviation of the heading noise, radians."
    )
    noise_offset: Annotated[float, Field(gt=0)] = Field(
        default=0.3, description="Standard deviation of the offset noise (fraction of the half width)."
    )
    noise_depth_m: Annotated[float, Field(gt=0)] = Field(
        default=0.025, description="Standard deviation of the depth noise, metres."
    )
    noise_height: Annotated[float, Field(gt=0)] = Field(
        default=0.2, description="Standard deviation of the height noise (fraction of the object's height)."
    )
    explore_fraction: Annotated[float, Field(ge=0, le=1)] = Field(
        default=0.25, description="Share of the samples whose headings are drawn uniformly (keeps MPPI exploring)."
    )


# ------------------------------------------------------------------------------ the cost and the action geometry


def state_cost(scene: SceneSpec, poses: dict[str, Pose]) -> float:
    """The target object's 6D pose error in tolerance units (0 at the target; see the module docstring)."""
    target = scene.target
    pose = poses[target.object]
    spec = scene.object(target.object)
    cost = 0.0
    if lowest_z(spec, pose) < scene.table.height - 0.02:
        cost += FELL_COST
    if target.region is not None:
        outside = [max(0.0, abs(p - c) - h) for p, c, h in zip(pose.position, target.region.center,
                                                              target.region.half_extents, strict=True)]  # fmt: skip
        return cost + float(np.linalg.norm(outside)) / 0.03
    assert target.pose is not None
    tol = target.tolerances
    pe = position_error_m(pose.position, target.pose.position)
    oe = orientation_error_deg(spec, pose.orientation, target.pose.orientation)
    return cost + pe / tol.position_m + oe / tol.orientation_deg


def lowest_z(spec: Any, pose: Pose) -> float:
    return float(box_corners(pose.position, pose.orientation, spec.size)[:, 2].min())


def relative_poke(scene: SceneSpec, params: np.ndarray) -> RelativePoke:
    """The poke of parameters ``(heading, offset, depth, height)`` at the target object (wherever it is then)."""
    heading, offset, depth, height = (float(v) for v in params)
    return RelativePoke(object=scene.target.object, heading=heading, offset=offset, depth=depth, height=height)


def to_poke(scene: SceneSpec, poses: dict[str, Pose], params: np.ndarray) -> PokeAction:
    """The world-frame poke of parameters ``(heading, offset, depth, height)`` at the target object's pose."""
    return relative_poke(scene, params).resolve(scene, poses)


def rollout_sequences(scene: SceneSpec, params: np.ndarray) -> list[list[PokeAction | RelativePoke]]:
    """The rollout request's sequences for ``samples`` x ``horizon`` x 4 parameters.

    Relative pokes: the twin places each at the pose the sequence's earlier pokes left the object in, which is
    where the executor will carry it out after the nominal sequence is shifted (the first at the observed pose).
    """
    return [[relative_poke(scene, a) for a in seq] for seq in params]


def reachable(scene: SceneSpec, poke: PokeAction) -> bool:
    """Whether the arm's tool centre point reaches the poke's start and end (the executor's IK reach limit)."""
    shoulder = np.asarray(scene.robot.base_pose.position, dtype=float) + np.array([0.0, 0.0, SHOULDER_HEIGHT_M])
    z = poke.tip_z + FINGERTIP_BELOW_TCP_M
    return all(
        float(np.linalg.norm(np.array([x, y, z]) - shoulder)) <= REACH_MARGIN * MAX_REACH_M
        for x, y in (poke.start, poke.end())
    )


def clip_params(a: np.ndarray, settings: MPPISettings) -> np.ndarray:
    """Parameters inside their bounds (headings wrapped to (-pi, pi])."""
    out = a.copy()
    out[..., 0] = (out[..., 0] + math.pi) % (2 * math.pi) - math.pi
    out[..., 1] = np.clip(out[..., 1], *OFFSET_BOUNDS)
    out[..., 2] = np.clip(out[..., 2], MIN_DEPTH_M, settings.max_depth_m)
    out[..., 3] = np.clip(out[..., 3], *HEIGHT_BOUNDS)
    return out


# ------------------------------------------------------------------------------ the controller


@dataclass
class MPPIController:
    """The nominal poke sequence and its update rule; the rollouts are the caller's ``rollout`` callable."""

    scene: SceneSpec
    settings: MPPISettings
    seed: int = 0
    mean: np.ndarray = field(init=False)
    rng: np.random.Generator = field(init=False)

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        h = self.settings.horizon
        self.mean = np.tile(np.array([0.0, 0.0, 0.03, 0.4]), (h, 1))
        self.mean[:, 0] = self.rng.uniform(-math.pi, math.pi)

    def sample(self) -> np.ndarray:
        """``samples`` x ``horizon`` x 4 parameters: the nominal sequence first, then noisy copies."""
        s = self.settings
        sigma = np.array([s.noise_heading_rad, s.noise_offset, s.noise_depth_m, s.noise_height])
        eps = self.rng.normal(size=(s.samples, s.horizon, 4)) * sigma
        eps[0] = 0.0
        params = self.mean[None] + eps
        n_explore = round(s.explore_fraction * (s.samples - 1))
        if n_explore:
            params[1 : 1 + n_explore, :, 0] = self.rng.uniform(-math.pi, math.pi, size=(n_explore, s.horizon))
        return clip_params(params, s)

    def costs(self, result: RolloutResult) -> np.ndarray:
        """The cost of every rolled-out sequence (with the penalties of its blocked and unreachable pokes)."""
        out = []
        for o in result.outcomes:
            steps = [state_cost(self.scene, poses) for poses in o.poses]
            unreachable = sum(not reachable(self.scene, poke) for poke in o.actions)
            out.append(sum(steps) + steps[-1] + BLOCKED_COST * sum(o.blocked) + UNREACHABLE_COST * unreachable)
        return np.asarray(out)

    def update(self, params: np.ndarray, costs: np.ndarray) -> None:
        """The MPPI average: weights ``exp(-(c - min c) / lambda)``; the heading by its circular mean."""
        w = np.exp(-(costs - costs.min()) / self.settings.temperature)
        w /= w.sum()
        mean = np.einsum("k,khd->hd", w, params)
        mean[:, 0] = np.arctan2(
            np.einsum("k,kh->h", w, np.sin(params[:, :, 0])), np.einsum("k,kh->h", w, np.cos(params[:, :, 0]))
        )
        self.mean = clip_params(mean, self.settings)

    def shift(self) -> None:
        """Drop the executed poke; the last one is repeated."""
        self.mean = np.concatenate([self.mean[1:], self.mean[-1:]], axis=0)


def run_episode(
    twin: Any,
    executor: Any,
    scene: SceneSpec,
    *,
    episode_id: str,
    seed: int,
    settings: MPPISettings | None = None,
) -> dict[str, Any]:
    """One MPPI episode against a twin client (``rollouts``) and an executor client; the trial's outcome.

    Returns ``success``, the final ``position_error_m`` / ``orientation_error_deg`` / ``in_region``, ``pokes``
    executed, ``rollouts`` simulated, ``rollout_wall_s`` (time waiting for the twin), ``stopped`` (why it
    ended: ``success``, ``step_budget``, ``time_budget``) and ``errors`` (failed pokes, which do not end it).
    """
    from services.gateway.jobs.evaluation import evaluate_target

    s = settings or MPPISettings()
    started = time.monotonic()
    executor.create_episode(EpisodeCreate(episode_id=episode_id, scene=scene, seed=seed))
    poses = executor.state(episode_id).object_poses
    ctl = MPPIController(scene, s, seed=seed)
    errors: list[dict[str, Any]] = []
    rollouts, rollout_wall, pokes, stopped = 0, 0.0, 0, "step_budget"
    costs_log: list[float] = []
    try:
        for k in range(s.step_budget):
            if evaluate_target(scene, poses).success:
                stopped = "success"
                break
            if time.monotonic() - started > s.time_budget_s:
                stopped = "time_budget"
                break
            for _ in range(s.iterations):
                params = ctl.sample()
                seqs = rollout_sequences(scene, params)
                t0 = time.monotonic()
                result = twin.rollouts(
                    RolloutRequest(scene=scene, object_poses=poses, sequences=seqs, chunk_size=s.chunk_size)
                )
                rollout_wall += time.monotonic() - t0
                rollouts += len(seqs)
                ctl.update(params, ctl.costs(result))
            action = to_poke(scene, poses, ctl.mean[0])
            step = PlanStep(primitive="poke", object=scene.target.object, params=action.to_params())
            feedback = executor.step(episode_id, StepRequest(step_id=f"{episode_id}-poke{k}", step=step))
            pokes += 1
            if not feedback.success and feedback.error is not None:
                errors.append({"attempt": 0, "job": "poke", "step_index": k, "code": feedback.error.code.value,
                               "message": feedback.error.message})  # fmt: skip
            poses = feedback.object_poses
            costs_log.append(round(state_cost(scene, poses), 3))
            ctl.shift()
        else:
            if evaluate_target(scene, poses).success:
                stopped = "success"
    finally:
        with contextlib.suppress(Exception):  # best effort: the executor evicts idle episodes anyway
            executor.delete_episode(episode_id)
    final = evaluate_target(scene, poses)
    return {
        "success": final.success,
        "position_error_m": final.position_error_m,
        "orientation_error_deg": final.orientation_error_deg,
        "in_region": final.in_region,
        "message": final.message,
        "pokes": pokes,
        "rollouts": rollouts,
        "rollout_wall_s": round(rollout_wall, 3),
        "stopped": stopped,
        "cost_trace": costs_log,
        "errors": errors,
    }
