"""The execution backend seam: what an episode needs from an arm and its world.

An episode talks to a :class:`Driver`, never to pybullet directly. This release has one driver,
:class:`SimDriver` (pybullet Franka Panda plus the scene built from the spec). A real cell (an
xArm with a camera and a pose estimator) plugs in by implementing the same members and
registering a factory in :data:`DRIVERS` under a new ``EXECUTOR_BACKEND`` name; nothing else in
the service changes. There is deliberately no stand-in real driver.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Protocol

import numpy as np

from adaptpnp.contracts.common import ErrorCode, Pose
from adaptpnp.contracts.execution import MotionRecording, StepRequest
from adaptpnp.contracts.observation import HeldObject, Observation, SceneDescription
from adaptpnp.contracts.scene import SceneSpec
from adaptpnp.geometry import quat_to_matrix
from adaptpnp.sim.render import describe, observe
from adaptpnp.sim.world import World
from services.executor.arm import HOME_JOINTS, Arm, MotionError
from services.executor.motion import MotionPlanner
from services.executor.recording import MotionRecorder
from services.executor.settings import ExecutorSettings
from services.executor.skills import SkillResult, run_step, validate_step
from services.executor.skills.base import objects_off_table

log = logging.getLogger("adaptpnp.executor")


class Driver(Protocol):
    """An execution environment for one episode (simulated or real). Not thread safe: callers serialise."""

    @property
    def time_s(self) -> float:
        """Time since the episode started (simulated seconds for the simulator), seconds."""
        ...

    def object_poses(self) -> dict[str, Pose]:
        """Current pose of every movable object."""
        ...

    def held(self) -> HeldObject | None:
        """The object in the gripper and its grasp transform, or None when the hand is empty."""
        ...

    def description(self) -> SceneDescription:
        """The structured scene description of an observation, without rendering anything."""
        ...

    def observation(self, *, depth: bool) -> Observation:
        """An observation: image, optional depth, object poses, camera matrices, scene description."""
        ...

    def validate(self, request: StepRequest) -> None:
        """Raise ``StepRequestError`` when a step cannot be executed as written (nothing moves)."""
        ...

    def execute(self, request: StepRequest, *, seed: int) -> SkillResult:
        """Run one step to completion; the world is never rolled back afterwards."""
        ...

    def close(self) -> None:
        """Release the backend's resources."""
        ...


class SimDriver:
    """The pybullet simulation: the scene from the spec, a Franka Panda, and the skill library."""

    def __init__(self, spec: SceneSpec, *, seed: int = 0, record_hz: float | None = None) -> None:
        self.spec = spec
        self.world = World(spec)
        #: Samples per simulated second of each step's motion (0: none; default EXECUTOR_RECORD_HZ); the last
        #: step's recording is ``last_motion``.
        self.record_hz = ExecutorSettings().record_hz if record_hz is None else record_hz
        self.last_motion: MotionRecording | None = None
        try:
            self.arm = Arm(self.world, seed=seed)
            self.world.settle(max_steps=240)
        except Exception:
            self.world.close()
            raise

    @property
    def time_s(self) -> float:
        return self.world.sim_time

    def object_poses(self) -> dict[str, Pose]:
        return self.world.object_poses()

    def held(self) -> HeldObject | None:
        if self.arm.holding is None or self.arm.held_in_hand is None:
            return None
        pos, orn = self.arm.held_in_hand
        return HeldObject(object=self.arm.holding, in_hand=Pose(position=pos, orientation=orn))

    def description(self) -> SceneDescription:
        return describe(self.world)

    def observation(self, *, depth: bool) -> Observation:
        obs = observe(self.world, with_depth=depth)
        obs.held = self.held()
        return obs

    def validate(self, request: StepRequest) -> None:
        validate_step(self.world, request)

    def execute(self, request: StepRequest, *, seed: int) -> SkillResult:
        """Run the step (:meth:`_execute`) while recording its motion into ``last_motion``."""
        self.last_motion = None
        recorder = MotionRecorder(self.world, self.arm, self.record_hz)
        try:
            with recorder:
                return self._execute(request, seed=seed)
        finally:
            self.last_motion = recorder.recording()  # also of a step that crashed, up to the crash

    def _execute(self, request: StepRequest, *, seed: int) -> SkillResult:
        result = run_step(self.world, self.arm, request, seed=seed)
        off = objects_off_table(self.world, held=self.arm.holding)
        if off and result.code is not ErrorCode.object_fell:
            # an object left the table (often a neighbour the skill shoved): report it at once, by name
            result = SkillResult.fail(ErrorCode.object_fell, "; ".join(off), actions=result.actions, log=result.log)
        if self.arm.holding is None:
            # leave the camera's view clear for the next observation
            try:
                self._go_home()
            except MotionError as exc:
                log.warning("could not fold the arm home after %s: %s", request.step.label(), exc.message)
                result.log.append(f"arm could not return home: {exc.message}")
        return result

    def _go_home(self) -> None:
        """Fold the arm home: straight up then a joint move; when straight up has no joint solution (the hand low
        and tilted far out, after a side release), back the hand out along its axis and plan a collision-free
        joint path home. Raises :class:`MotionError` when none works (the next skill then refuses to start low)."""
        try:
            self.arm.move_to_home()
            return
        except MotionError as exc:
            first = exc
        here, orn = self.arm.fk(self.arm._q_cmd)
        back = -quat_to_matrix(orn)[:, 2]
        for dist in (0.06, 0.03):
            goal = np.asarray(here) + back * dist
            if goal[2] < here[2]:
                break
            try:
                self.arm.move_linear(tuple(goal), orn, speed=0.1)
                break
            except MotionError:
                continue
        planner = MotionPlanner(self.arm, self.world.spec, self.world.object_poses(), margin_m=0.005)
        try:
            path = planner.plan(self.arm._q_cmd, np.asarray(HOME_JOINTS, dtype=float), time_budget_s=3.0, seed=0)
        except MotionError as exc:
            raise MotionError(exc.code, f"{first.message}; and no collision-free path home: {exc.message}") from exc
        finally:
            planner.close()
        self.arm.follow_joint_path(path[1:])

    def close(self) -> None:
        self.arm.close()
        self.world.close()


#: Backends by ``EXECUTOR_BACKEND`` name: a factory of a driver for a scene and a seed.
DRIVERS: dict[str, Callable[[SceneSpec, int], Driver]] = {
    "sim": lambda spec, seed: SimDriver(spec, seed=seed),
}
