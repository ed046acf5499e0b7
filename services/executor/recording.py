"""Recording a step's motion for replays: the arm's joints and the objects' poses at a modest rate.

A :class:`MotionRecorder` wraps its world's ``step`` for the duration of a step (every simulated step of
every skill goes through ``World.step``), splitting long ``step(n)`` calls so a sample is taken every
``1 / rate_hz`` simulated seconds, plus one at the start and one at the end. The result is a
:class:`~adaptpnp.contracts.execution.MotionRecording` that travels back in the step's feedback
(``ExecutionFeedback.motion``), so the gateway can replay a task after the executor's episode is gone.

Sizes: at the default 10 Hz a 20 s step is about 200 frames of 9 joints and 7 numbers per object (about
30 kB of JSON for one object); past ``max_frames`` every other frame is dropped and the rate halved.
"""

from __future__ import annotations

from typing import Any

from adaptpnp.contracts.execution import MotionFrame, MotionRecording

#: Samples per simulated second by default (enough for a smooth replay, cheap to carry).
DEFAULT_RATE_HZ = 10.0

#: Most frames one step keeps (the rate halves past it).
MAX_FRAMES = 600


class MotionRecorder:
    """Samples ``arm``'s joints and ``world``'s object poses while it is entered (a context manager).

    ``world`` is an :class:`adaptpnp.sim.world.World`; ``arm`` an :class:`services.executor.arm.Arm` (its
    ``robot_id``, ``arm_joints`` and ``finger_joints`` are read). A ``rate_hz`` of 0 records nothing.
    """

    def __init__(self, world: Any, arm: Any, rate_hz: float = DEFAULT_RATE_HZ, *, max_frames: int = MAX_FRAMES) -> None:
        self.world = world
        self.arm = arm
        self.rate_hz = float(rate_hz)
        self.max_frames = max_frames
        self.joint_indices = [int(j) for j in [*arm.arm_joints, *arm.finger_joints]]
        self.frames: list[MotionFrame] = []
        self._t0 = 0.0
        self._next = 0.0
        self._step_fn: Any = None

    @property
    def enabled(self) -> bool:
        return self.rate_hz > 0

    def sample(self) -> None:
        """Take one frame now."""
        import pybullet as p

        w = self.world
        states = p.getJointStates(self.arm.robot_id, self.joint_indices, physicsClientId=w.client)
        objects = {}
        for name in w.object_names:
            pos, orn = p.getBasePositionAndOrientation(w.body_ids[name], physicsClientId=w.client)
            objects[name] = [round(float(v), 5) for v in (*pos, *orn)]
        self.frames.append(
            MotionFrame(
                t=round(w.sim_time - self._t0, 4),
                joints=[round(float(s[0]), 5) for s in states],
                objects=objects,
            )
        )
        if len(self.frames) > self.max_frames:
            self.frames = self.frames[::2]
            self.rate_hz /= 2

    def _step(self, n: int = 1) -> None:
        step, dt = self._step_fn, self.world.time_step
        left = int(n)
        while left > 0:
            due = max(1, round((self._next - (self.world.sim_time - self._t0)) / dt))
            k = min(left, due)
            step(k)
            left -= k
            if self.world.sim_time - self._t0 >= self._next - dt / 2:
                self.sample()
                self._next += 1.0 / self.rate_hz

    def __enter__(self) -> MotionRecorder:
        if not self.enabled:
            return self
        self._t0 = self.world.sim_time
        self._next = 1.0 / self.rate_hz
        self.sample()
        self._step_fn = self.world.step
        self.world.step = self._step  # an instance attribute: shadows World.step until __exit__
        return self

    def __exit__(self, *_: object) -> None:
        if not self.enabled or self._step_fn is None:
            return
        del self.world.step
        self._step_fn = None
        if not self.frames or self.frames[-1].t < round(self.world.sim_time - self._t0, 4):
            self.sample()

    def recording(self) -> MotionRecording | None:
        """What was recorded (None when recording is off)."""
        if not self.enabled:
            return None
        return MotionRecording(rate_hz=self.rate_hz, joint_indices=self.joint_indices, frames=self.frames)
