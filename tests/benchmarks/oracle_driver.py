"""Drive a benchmark task's oracle plan straight through the executor, with sub-goals sampled in the twin.

What the gateway's episode loop does, without the gateway and the planner: each sampled step's
anchor is the target pose (``place="target"``), the twin (the real sampler, in process) returns
ranked candidates, and the candidate chosen is the one nearest the scene target (symmetry-aware
orientation error first, then distance): what a selector that looks at the target picks.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from adaptpnp.benchmarks import get
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.execution import EpisodeCreate, ExecutionFeedback, StepRequest
from adaptpnp.contracts.plan import PlanSkeleton, PlanStep, Primitive
from adaptpnp.contracts.scene import SceneSpec, orientation_error_deg, position_error_m
from adaptpnp.contracts.twin import SampleRequest
from adaptpnp.geometry import yaw_of
from services.executor.episodes import EpisodeManager
from services.twin.pipeline import sample
from services.twin.world_cache import WorldCache

SAMPLED = {Primitive.push, Primitive.rotate, Primitive.moveto}


@dataclass
class Trial:
    """One oracle run: per-step feedback and the final errors against the scene target."""

    seed: int
    success: bool = False
    position_error_m: float | None = None
    orientation_error_deg: float | None = None
    feedback: list[ExecutionFeedback] = field(default_factory=list)
    wall_s: float = 0.0

    def brief(self) -> str:
        steps = ", ".join(f"{'ok' if f.success else (f.error.code.value if f.error else '?')}" for f in self.feedback)
        pe = "-" if self.position_error_m is None else f"{self.position_error_m * 100:.1f} cm"
        oe = "-" if self.orientation_error_deg is None else f"{self.orientation_error_deg:.1f} deg"
        return f"seed {self.seed}: success={self.success} [{steps}] {pe} {oe} {self.wall_s:.1f} s"


def choose(spec: SceneSpec, candidates: list, name: str) -> Pose:
    """The candidate nearest the scene's target pose (orientation first, then position)."""
    target = spec.target.pose
    obj = spec.object(name)
    assert target is not None

    def key(c):  # type: ignore[no-untyped-def]
        return (
            round(orientation_error_deg(obj, c.pose.orientation, target.orientation) / 5.0),
            position_error_m(c.pose.position, target.position),
        )

    return min(candidates, key=key).pose


def run_oracle(task: str, seed: int, plan: PlanSkeleton, manager: EpisodeManager, cache: WorldCache) -> Trial:
    """Execute ``plan`` on the task's scene for ``seed``; stops at the first failed step."""
    t0 = time.perf_counter()
    spec = get(task).make_scene(seed)
    trial = Trial(seed=seed)
    episode = f"{task}-{seed}-oracle"
    manager.create(EpisodeCreate(episode_id=episode, scene=spec, seed=seed))
    try:
        for i, step in enumerate(plan.steps):
            subgoal = None
            poses = manager.observation(episode, depth=False).object_poses
            if step.primitive in SAMPLED:
                assert step.params.get("place") == "target" and spec.target.pose is not None
                result = sample(
                    SampleRequest(
                        scene=spec,
                        object_poses=poses,
                        step=step,
                        next_step=plan.steps[i + 1] if i + 1 < len(plan.steps) else None,
                        anchor=tuple(spec.target.pose.position),
                        anchor_yaw=yaw_of(spec.target.pose.orientation),
                        n_candidates=32,
                        render=False,
                        seed=seed * 101 + i,
                    ),
                    cache=cache,
                )
                subgoal = choose(spec, result.candidates, step.object or spec.target.object)
            elif step.object is not None:
                subgoal = poses[step.object]
            fb = manager.execute(episode, StepRequest(step_id=f"s{i}", step=step, subgoal=subgoal))
            trial.feedback.append(fb)
            if not fb.success:
                break
        final = manager.observation(episode, depth=False).object_poses[spec.target.object]
        target = spec.target.pose
        assert target is not None
        trial.position_error_m = position_error_m(final.position, target.position)
        trial.orientation_error_deg = orientation_error_deg(
            spec.object(spec.target.object), final.orientation, target.orientation
        )
        tol = spec.target.tolerances
        trial.success = (
            all(f.success for f in trial.feedback)
            and len(trial.feedback) == len(plan.steps)
            and trial.position_error_m <= tol.position_m
            and trial.orientation_error_deg <= tol.orientation_deg
        )
    finally:
        manager.delete(episode)
        trial.wall_s = time.perf_counter() - t0
    return trial


def description_of(task: str, seed: int, manager: EpisodeManager) -> object:
    """The scene description an oracle plan is built from (the executor's observation of a fresh episode)."""
    spec = get(task).make_scene(seed)
    episode = f"{task}-{seed}-describe"
    manager.create(EpisodeCreate(episode_id=episode, scene=spec, seed=seed))
    try:
        return manager.observation(episode, depth=False).description
    finally:
        manager.delete(episode)


__all__ = ["Trial", "choose", "description_of", "run_oracle"]


def card_chain(push_goal: Pose, target: Pose, obj: str = "card") -> list[StepRequest]:
    """The card tasks' oracle chain as direct executor steps (no twin): push onto the fixture to ``push_goal``
    (8 mm / 10 degrees), grasp, carry to the ``target`` pose, release."""
    steps: list[tuple[Primitive, Pose | None, dict[str, float]]] = [
        (Primitive.push, push_goal, {"position_tolerance_m": 0.008, "orientation_tolerance_deg": 10.0}),
        (Primitive.grasp, None, {}),
        (Primitive.moveto, target, {}),
        (Primitive.release, None, {}),
    ]
    return [
        StepRequest(
            step_id=f"s{i}",
            step=PlanStep(primitive=primitive, object=None if primitive is Primitive.release else obj),
            subgoal=subgoal,
            **kw,
        )
        for i, (primitive, subgoal, kw) in enumerate(steps)
    ]
