"""A simulated Franka Panda in an existing :class:`~adaptpnp.sim.world.World`: kinematics, motion, gripper.

Facts this module is built on (from a feasibility study in this simulator):

- pybullet ignores URDF ``<mimic>``: the two fingers are coupled by a gear constraint (ratio -1);
  the total aperture is 8 cm and the fingers squeeze with 20-40 N.
- ``calculateInverseKinematics`` honours joint limits only with the null-space arguments, and
  then stops a few millimetres short; so :meth:`Arm.solve_ik` runs a null-space solve (inside
  the limits) followed by a plain refinement from there, checks every answer by forward
  kinematics and retries from seeded random restarts before giving up with ``ik_failure``.
  IK and FK run on a kinematic copy of the arm in a private pybullet client, so solving never
  disturbs the physics world.
- Pressing down under position control gives over 100 N: no motion may command the fingertips
  below the table top (:class:`MotionError` ``collision`` otherwise).
- Cartesian moves are straight lines cut into small IK waypoints tracked by position-controlled
  joints while the world steps. Joint-space moves are for transit at height only.

The world is never rolled back: what a motion did to the objects stays done.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p

from adaptpnp.contracts.common import ErrorCode
from adaptpnp.geometry import quat_angle, quat_to_matrix
from adaptpnp.panda import (
    ARM_JOINT_NAMES,
    FINGER_CENTER_Z_M,
    FINGER_HALF_EXTENTS_M,
    FINGERTIP_BELOW_TCP_M,
    FINGERTIP_CONTACT_BELOW_TCP_M,
    MAX_APERTURE_M,
    MAX_REACH_M,
    PANDA_URDF,
    READY_JOINTS,
    TCP_LINK_NAME,
    MotionError,
    PandaKinematics,
    load_panda,
    top_down_orientation,
)
from adaptpnp.sim.world import World

FINGER_JOINT_NAMES = ("panda_finger_joint1", "panda_finger_joint2")
#: The hand's lower face lies this far above the fingertip bottoms, metres.
HAND_ABOVE_FINGERTIP_M = 0.046
#: Half extents of the closed fingertips seen from above (along the closing axis, across it), metres.
#: Pushing across the closing axis presents a flat face about 4-5 cm wide, and the hand overhangs by only 1.5 cm.
FINGERTIP_HALF_EXTENTS_M = (0.026, 0.011)
#: Squeeze force of each finger, newtons.
DEFAULT_GRIP_FORCE_N = 30.0
#: Never command the fingertips closer than this to the table top, metres.
TABLE_CLEARANCE_M = 0.003

#: Joint angles that fold the arm above its base, out of the top-down camera's view of the table.
HOME_JOINTS = (0.0, -1.76, 0.0, -2.8, 0.0, 1.1, 0.785)

#: Cartesian speeds, m/s. Pushes must stay at or below 0.15 m/s.
PUSH_SPEED = 0.1
TRANSIT_SPEED = 0.25
VERTICAL_SPEED = 0.2
#: Simulation steps between two Cartesian waypoints (1/60 s at 240 Hz).
STEPS_PER_WAYPOINT = 4


@dataclass(frozen=True)
class MoveResult:
    """How a motion ended: where the tool centre point is and how far from the commanded end it stopped."""

    position: tuple[float, float, float]
    tracking_error_m: float
    steps: int
    aborted: bool = False


def closing_axis(yaw: float) -> np.ndarray:
    """World direction the fingers close along for a top-down hand at ``yaw``."""
    return np.array([math.sin(yaw), -math.cos(yaw), 0.0])


def _slerp(a: Sequence[float], b: Sequence[float], t: float) -> tuple[float, float, float, float]:
    qa, qb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    d = float(np.dot(qa, qb))
    if d < 0:
        qb, d = -qb, -d
    if d > 0.9995:
        q = qa + t * (qb - qa)
    else:
        th = math.acos(d)
        q = (math.sin((1 - t) * th) * qa + math.sin(t * th) * qb) / math.sin(th)
    q = q / np.linalg.norm(q)
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


class Arm:
    """A Franka Panda loaded into a world's pybullet client at the scene's robot base pose."""

    def __init__(self, world: World, *, seed: int = 0, grip_force_n: float = DEFAULT_GRIP_FORCE_N) -> None:
        if not 20.0 <= grip_force_n <= 40.0:
            raise ValueError(f"grip force {grip_force_n} N is outside the 20-40 N the fingers are rated for")
        self.world = world
        self.client = world.client
        self.rng = np.random.default_rng([seed, 0xA4])
        self.grip_force_n = grip_force_n
        base = world.spec.robot.base_pose
        self.base_position = np.asarray(base.position, dtype=float)
        self.base_orientation = tuple(base.orientation)
        self.robot_id = load_panda(self.client, base.position, base.orientation)
        #: The kinematic copy IK and FK run on (a private client: solving never disturbs the world).
        self.kin = PandaKinematics(base.position, base.orientation)
        names = {
            p.getJointInfo(self.robot_id, j, physicsClientId=self.client)[1].decode(): j
            for j in range(p.getNumJoints(self.robot_id, physicsClientId=self.client))
        }
        links = {
            p.getJointInfo(self.robot_id, j, physicsClientId=self.client)[12].decode(): j
            for j in range(p.getNumJoints(self.robot_id, physicsClientId=self.client))
        }
        self.arm_joints = [names[n] for n in ARM_JOINT_NAMES]
        self.finger_joints = [names[n] for n in FINGER_JOINT_NAMES]
        self.finger_links = list(self.finger_joints)  # a joint's child link has the joint's index
        self.tcp_link = links[TCP_LINK_NAME]
        self.movable_joints = [
            j
            for j in range(p.getNumJoints(self.robot_id, physicsClientId=self.client))
            if p.getJointInfo(self.robot_id, j, physicsClientId=self.client)[2] != p.JOINT_FIXED
        ]
        info = [p.getJointInfo(self.robot_id, j, physicsClientId=self.client) for j in self.arm_joints]
        self.lower = np.array([i[8] for i in info])
        self.upper = np.array([i[9] for i in info])
        self.max_force = np.array([i[10] for i in info])
        self.max_velocity = np.array([i[11] for i in info])
        for j in self.finger_links:
            p.changeDynamics(self.robot_id, j, lateralFriction=1.0, spinningFriction=0.001, physicsClientId=self.client)
        gear = p.createConstraint(
            self.robot_id,
            self.finger_joints[0],
            self.robot_id,
            self.finger_joints[1],
            jointType=p.JOINT_GEAR,
            jointAxis=[1, 0, 0],
            parentFramePosition=[0, 0, 0],
            childFramePosition=[0, 0, 0],
            physicsClientId=self.client,
        )
        p.changeConstraint(gear, gearRatio=-1, erp=0.1, maxForce=50, physicsClientId=self.client)
        self.holding: str | None = None
        #: Pose of the held object in the tool-centre-point frame (position, quaternion), set by a grasp.
        self.held_in_hand: tuple[tuple[float, float, float], tuple[float, float, float, float]] | None = None
        self._finger_target = MAX_APERTURE_M / 2
        self.reset_joints(HOME_JOINTS, aperture=MAX_APERTURE_M)
        self._q_cmd = np.array(HOME_JOINTS, dtype=float)

    # -- state --------------------------------------------------------------------------------

    @property
    def table_top(self) -> float:
        """World z of the support surface."""
        return self.world.spec.table.height

    def joint_positions(self) -> np.ndarray:
        """Current angles of the seven arm joints, radians."""
        states = p.getJointStates(self.robot_id, self.arm_joints, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def tcp_pose(self) -> tuple[np.ndarray, tuple[float, float, float, float]]:
        """World position and orientation of the tool centre point (between the fingertips)."""
        ls = p.getLinkState(self.robot_id, self.tcp_link, computeForwardKinematics=True, physicsClientId=self.client)
        return np.asarray(ls[4], dtype=float), tuple(ls[5])  # type: ignore[return-value]

    def finger_positions(self) -> tuple[float, float]:
        """Travel of each finger from closed, metres (0 to 0.04)."""
        states = p.getJointStates(self.robot_id, self.finger_joints, physicsClientId=self.client)
        return float(states[0][0]), float(states[1][0])

    def aperture(self) -> float:
        """Current total finger opening, metres."""
        states = p.getJointStates(self.robot_id, self.finger_joints, physicsClientId=self.client)
        return float(states[0][0] + states[1][0])

    def fingertip_z(self) -> float:
        """World z of the lowest fingertip point (for a top-down hand)."""
        return float(self.tcp_pose()[0][2]) - FINGERTIP_BELOW_TCP_M

    def reset_joints(self, q: Sequence[float], *, aperture: float | None = None) -> None:
        """Teleport the arm (only for building the episode: never while objects are in play)."""
        for j, v in zip(self.arm_joints, q, strict=True):
            p.resetJointState(self.robot_id, j, float(v), physicsClientId=self.client)
        if aperture is not None:
            self._finger_target = aperture / 2
            for j in self.finger_joints:
                p.resetJointState(self.robot_id, j, aperture / 2, physicsClientId=self.client)
        self._q_cmd = np.asarray(q, dtype=float)
        self._command(self._q_cmd)

    def contacts(self, name: str) -> list[tuple]:
        """Contact points between the arm (any link) and a named body, after the last step."""
        return list(
            p.getContactPoints(bodyA=self.robot_id, bodyB=self.world.body_id(name), physicsClientId=self.client)
        )

    def contact_force(self, name: str) -> float:
        """Total normal force between the arm and a named body, newtons (after the last step)."""
        return float(sum(c[9] for c in self.contacts(name)))

    def finger_contacts(self, name: str) -> tuple[bool, bool]:
        """Whether the left and the right finger touch a named body."""
        links = {c[3] for c in self.contacts(name)}
        return self.finger_links[0] in links, self.finger_links[1] in links

    def close(self) -> None:
        """Disconnect the private kinematics client (the world owns, and closes, the physics client)."""
        self.kin.close()

    # -- kinematics ---------------------------------------------------------------------------

    def fk(self, q: Sequence[float]) -> tuple[np.ndarray, tuple[float, float, float, float]]:
        """Tool centre point pose for joint angles ``q`` (on the kinematic copy; the world is untouched)."""
        return self.kin.fk(q)

    def canonical_joints(self, pos: Sequence[float], orn: Sequence[float]) -> np.ndarray:
        """The ready pose turned towards ``pos``, with the wrist angle matching the hand's heading in ``orn``."""
        return self.kin.canonical_joints(pos, orn)

    def refine_ik(
        self,
        pos: Sequence[float],
        orn: Sequence[float],
        q_seed: Sequence[float],
        *,
        tol_m: float = 0.002,
        tol_rad: float = math.radians(2.0),
    ) -> np.ndarray | None:
        """A nearby solution from ``q_seed`` (for consecutive waypoints); None if not within tolerance.

        One null-space step towards :meth:`canonical_joints` keeps long paths from drifting onto odd
        branches of the redundant arm; plain steps then make it exact.
        """
        return self.kin.refine(pos, orn, q_seed, tol_m=tol_m, tol_rad=tol_rad)

    def solve_ik(
        self,
        pos: Sequence[float],
        orn: Sequence[float],
        *,
        q_seed: Sequence[float] | None = None,
        restarts: int = 8,
        tol_m: float = 0.002,
        tol_rad: float = math.radians(2.0),
    ) -> np.ndarray:
        """Joint angles within limits putting the tool centre point at a pose, checked by FK.

        The null space pulls towards :meth:`canonical_joints` (elbow up, shoulder turned to the point,
        wrist mid-range), so solutions stay on one branch and consecutive targets do not flip the arm.
        Tries from that configuration, then from the seed (default: the current joints), then from
        ``restarts`` seeded random configurations. Raises :class:`MotionError` ``out_of_reach`` for a
        point beyond the arm's reach and ``ik_failure`` when no attempt is within ``tol_m`` / ``tol_rad``.
        """
        reach = self.kin.shoulder_distance(pos)
        if reach > MAX_REACH_M:
            raise MotionError(
                ErrorCode.out_of_reach,
                f"point ({pos[0]:.3f}, {pos[1]:.3f}, {pos[2]:.3f}) is {reach:.2f} m from the arm's shoulder, "
                "beyond its ~0.9 m reach; choose a sub-goal closer to the robot base",
            )
        seeds: list[np.ndarray] = [self.canonical_joints(pos, orn)]
        seeds.append(np.asarray(q_seed if q_seed is not None else self.joint_positions(), dtype=float))
        seeds += [self.rng.uniform(self.lower, self.upper) for _ in range(restarts)]
        q, best = self.kin.solve(pos, orn, seeds, tol_m=tol_m, tol_rad=tol_rad)
        if q is not None:
            return q
        raise MotionError(
            ErrorCode.ik_failure,
            f"no joint solution within limits puts the hand at ({pos[0]:.3f}, {pos[1]:.3f}, {pos[2]:.3f}) "
            f"after {len(seeds)} attempts (best residual {best[0] * 1000:.1f} mm, {math.degrees(best[1]):.1f} deg); "
            "the pose is outside the arm's dexterous workspace",
        )

    # -- control ------------------------------------------------------------------------------

    def _command(self, q: np.ndarray) -> None:
        p.setJointMotorControlArray(
            self.robot_id,
            self.arm_joints,
            p.POSITION_CONTROL,
            targetPositions=[float(v) for v in q],
            forces=[float(f) for f in self.max_force],
            positionGains=[0.3] * len(self.arm_joints),
            velocityGains=[1.0] * len(self.arm_joints),
            physicsClientId=self.client,
        )
        p.setJointMotorControlArray(
            self.robot_id,
            self.finger_joints,
            p.POSITION_CONTROL,
            targetPositions=[self._finger_target] * 2,
            forces=[self.grip_force_n] * 2,
            physicsClientId=self.client,
        )

    def _step(self, n: int) -> None:
        self.world.step(n)

    def wait(self, seconds: float) -> None:
        """Hold the current command while the world steps."""
        self._command(self._q_cmd)
        self._step(max(1, round(seconds / self.world.time_step)))

    def _converge(self, max_steps: int = 240, tol: float = 0.002) -> int:
        steps = 0
        while steps < max_steps:
            self._step(4)
            steps += 4
            if float(np.max(np.abs(self.joint_positions() - self._q_cmd))) < tol:
                break
        return steps

    def move_joints(self, q_target: Sequence[float], *, speed: float = 1.0) -> MoveResult:
        """Joint-space move at ``speed`` rad/s for the fastest joint. For transit at height only."""
        q_target = np.asarray(q_target, dtype=float)
        if np.any(q_target < self.lower - 1e-4) or np.any(q_target > self.upper + 1e-4):
            raise MotionError(ErrorCode.ik_failure, "joint target outside the arm's joint limits")
        q0 = self._q_cmd.copy()
        span = float(np.max(np.abs(q_target - q0)))
        n = max(1, math.ceil(span / (speed * STEPS_PER_WAYPOINT * self.world.time_step)))
        for i in range(1, n + 1):
            self._q_cmd = q0 + (q_target - q0) * (i / n)
            self._command(self._q_cmd)
            self._step(STEPS_PER_WAYPOINT)
        steps = n * STEPS_PER_WAYPOINT + self._converge()
        pos, _ = self.tcp_pose()
        target_pos, _ = self.fk(q_target)
        return MoveResult(tuple(pos), float(np.linalg.norm(pos - target_pos)), steps)  # type: ignore[arg-type]

    def finger_corners(self, pos: Sequence[float], orn: Sequence[float], aperture: float | None = None) -> np.ndarray:
        """World corners (16 x 3) of the two finger boxes for a tool centre point pose and total opening."""
        opening = 2 * self._finger_target if aperture is None else aperture
        hx, hy, hz = FINGER_HALF_EXTENTS_M
        rot = quat_to_matrix(orn)
        out = []
        for side in (-1.0, 1.0):
            cy = side * (opening / 2 + hy)
            for sx in (-1, 1):
                for sy in (-1, 1):
                    for sz in (-1, 1):
                        out.append((sx * hx, cy + sy * hy, FINGER_CENTER_Z_M + sz * hz))
        return np.asarray(out) @ rot.T + np.asarray(pos, dtype=float)

    def lowest_fingertip_over_table(
        self,
        pos: Sequence[float],
        orn: Sequence[float] | None = None,
        *,
        aperture: float | None = None,
        mesh_tips: bool = False,
    ) -> float:
        """World z of the lowest finger point above the table's footprint (fingers may pass below it beside it).

        For a hand pointing down this is the fingertip height. Returns +inf when no finger is over the table.
        ``aperture``: the opening to check at (default: the commanded one). ``mesh_tips``: where the fingertips
        really are (``FINGERTIP_CONTACT_BELOW_TCP_M``), not the deeper box model: the box's tip end is raised along
        the approach axis by the difference (a motion that must reach low, a push of a thin card).
        """
        slack = FINGERTIP_BELOW_TCP_M - FINGERTIP_CONTACT_BELOW_TCP_M if mesh_tips else 0.0
        if orn is None:
            return float(pos[2]) - FINGERTIP_BELOW_TCP_M + slack
        corners = self.finger_corners(pos, orn, aperture)
        if slack:
            approach = quat_to_matrix(orn)[:, 2]
            corners = corners.copy()
            corners[1::2] -= slack * approach  # the fingertip ends (the box corners ahead along the approach)
        t = self.world.spec.table
        over = (np.abs(corners[:, 0] - t.center[0]) <= t.size[0] / 2) & (
            np.abs(corners[:, 1] - t.center[1]) <= t.size[1] / 2
        )
        if not np.any(over):
            return math.inf
        return float(corners[over, 2].min())

    def check_height(
        self,
        pos: Sequence[float],
        orn: Sequence[float] | None = None,
        *,
        aperture: float | None = None,
        mesh_tips: bool = False,
    ) -> None:
        """Raise ``collision`` when the hand at this pose would put a fingertip over the table below its clearance
        (at the opening ``aperture``, default the commanded one; ``mesh_tips``: see
        :meth:`lowest_fingertip_over_table`)."""
        tip = self.lowest_fingertip_over_table(pos, orn, aperture=aperture, mesh_tips=mesh_tips)
        if tip < self.table_top + TABLE_CLEARANCE_M - 1e-9:
            raise MotionError(
                ErrorCode.collision,
                f"the motion would put the fingertips at z={tip:.3f} m, below the table top at "
                f"z={self.table_top:.3f} m plus {TABLE_CLEARANCE_M * 1000:.0f} mm clearance; command a higher pose",
            )

    def move_linear(
        self,
        pos: Sequence[float],
        orn: Sequence[float] | None = None,
        *,
        speed: float = TRANSIT_SPEED,
        stop_on_contact: str | None = None,
        abort_if: Callable[[], bool] | None = None,
        mesh_tips: bool = False,
    ) -> MoveResult:
        """Straight-line move of the tool centre point to ``pos`` (and ``orn``), tracked waypoint by waypoint.

        The path starts at the last commanded pose. ``stop_on_contact`` names a body: the move ends early
        once the arm touches it; ``abort_if`` is polled after every waypoint and ends the move when true
        (the result's ``aborted`` is then set). Raises :class:`MotionError` when a waypoint has no IK solution or would
        take the fingertips below the table top (``mesh_tips``: judged where they really are,
        :meth:`lowest_fingertip_over_table`).
        """
        end_pos = np.asarray(pos, dtype=float)
        # plan the whole path first: nothing moves when a waypoint is unreachable
        qs = self.linear_path(self._q_cmd, end_pos, orn, speed=speed, mesh_tips=mesh_tips)
        steps = 0
        for q in qs:
            self._q_cmd = q
            self._command(q)
            self._step(STEPS_PER_WAYPOINT)
            steps += STEPS_PER_WAYPOINT
            if stop_on_contact is not None and self.contacts(stop_on_contact):
                break
            if abort_if is not None and abort_if():
                # hold where the arm is now rather than where the path was going
                self._q_cmd = self.joint_positions()
                self._command(self._q_cmd)
                self._step(STEPS_PER_WAYPOINT)
                now, _ = self.tcp_pose()
                return MoveResult(tuple(now), float(np.linalg.norm(now - end_pos)), steps, aborted=True)  # type: ignore[arg-type]
        steps += self._converge(max_steps=120)
        now, _ = self.tcp_pose()
        return MoveResult(tuple(now), float(np.linalg.norm(now - end_pos)), steps)  # type: ignore[arg-type]

    def linear_path(
        self,
        q_start: Sequence[float],
        pos: Sequence[float],
        orn: Sequence[float] | None = None,
        *,
        speed: float = TRANSIT_SPEED,
        aperture: float | None = None,
        mesh_tips: bool = False,
    ) -> list[np.ndarray]:
        """The joint waypoints of :meth:`move_linear` from joints ``q_start`` (nothing moves): a straight line of the
        tool centre point to ``pos`` (and ``orn``), one waypoint per ``STEPS_PER_WAYPOINT`` steps at ``speed``.

        Raises :class:`MotionError` when the end pose would take the fingertips below the table top (at the opening
        ``aperture``, default the commanded one), a waypoint has no IK solution, or the line passes a singularity
        or joint limit (a joint would jump more than 0.5 rad).
        """
        if speed <= 0 or speed > 1.0:
            raise ValueError(f"speed {speed} m/s is outside (0, 1]")
        q_start = np.asarray(q_start, dtype=float)
        start_pos, start_orn = self.fk(q_start)
        end_orn = tuple(orn) if orn is not None else start_orn
        end_pos = np.asarray(pos, dtype=float)
        self.check_height(end_pos, end_orn, aperture=aperture, mesh_tips=mesh_tips)
        dist = float(np.linalg.norm(end_pos - start_pos))
        ang = quat_angle(start_orn, end_orn)
        dt = STEPS_PER_WAYPOINT * self.world.time_step
        n = max(1, math.ceil(max(dist / (speed * dt), ang / (1.5 * dt))))
        qs: list[np.ndarray] = []
        q_prev = q_start
        for i in range(1, n + 1):
            t = i / n
            wp = start_pos + (end_pos - start_pos) * t
            wo = _slerp(start_orn, end_orn, t)
            q = self.refine_ik(wp, wo, q_prev)
            if q is None:
                q = self.solve_ik(wp, wo, q_seed=q_prev, restarts=4)
                if float(np.max(np.abs(q - q_prev))) > 0.5 and i > 1:
                    raise MotionError(
                        ErrorCode.ik_failure,
                        f"the straight line to ({end_pos[0]:.3f}, {end_pos[1]:.3f}, {end_pos[2]:.3f}) passes a "
                        "singularity or joint limit (the arm would have to flip); choose another approach",
                    )
            qs.append(q)
            q_prev = q
        return qs

    def follow_joint_path(
        self,
        path: Sequence[Sequence[float]],
        *,
        speed: float = 1.0,
        on_waypoint: Callable[[], bool] | None = None,
    ) -> MoveResult:
        """Track a joint-space path (e.g. from a motion planner) at ``speed`` rad/s for the fastest joint.

        Segments are cut into waypoints commanded ``STEPS_PER_WAYPOINT`` steps apart; ``on_waypoint`` is
        called after each and stops the motion (``aborted``) when it returns true.
        """
        steps = 0
        dt = STEPS_PER_WAYPOINT * self.world.time_step
        for q_next in path:
            q_next = np.asarray(q_next, dtype=float)
            if np.any(q_next < self.lower - 1e-4) or np.any(q_next > self.upper + 1e-4):
                raise MotionError(ErrorCode.ik_failure, "a path waypoint lies outside the arm's joint limits")
            q0 = self._q_cmd.copy()
            n = max(1, math.ceil(float(np.max(np.abs(q_next - q0))) / (speed * dt)))
            for i in range(1, n + 1):
                self._q_cmd = q0 + (q_next - q0) * (i / n)
                self._command(self._q_cmd)
                self._step(STEPS_PER_WAYPOINT)
                steps += STEPS_PER_WAYPOINT
                if on_waypoint is not None and on_waypoint():
                    now, _ = self.tcp_pose()
                    return MoveResult(tuple(now), 0.0, steps, aborted=True)  # type: ignore[arg-type]
        steps += self._converge()
        pos, _ = self.tcp_pose()
        target, _ = self.fk(self._q_cmd)
        return MoveResult(tuple(pos), float(np.linalg.norm(pos - target)), steps)  # type: ignore[arg-type]

    def move_to_home(self) -> MoveResult:
        """Lift straight up if low, then fold into the home pose (out of the camera's view)."""
        pos, orn = self.fk(self._q_cmd)
        safe = self.table_top + 0.25
        if pos[2] < safe:
            self.move_linear((pos[0], pos[1], safe), orn, speed=VERTICAL_SPEED)
        return self.move_joints(HOME_JOINTS)

    def ensure_ready(self, yaw: float = 0.0, height: float = 0.3) -> None:
        """From the home pose (or anywhere high), go to a hand-down pose above the workspace."""
        pos, orn = self.fk(self._q_cmd)
        down = quat_to_matrix(orn)[2, 2] < -0.99
        if down and pos[2] > self.table_top + 0.08:
            return
        if pos[2] < self.table_top + 0.2:
            raise MotionError(ErrorCode.collision, "the hand is low and not pointing down; lift it before transit")
        target = self.base_position + np.array([0.45, 0.0, 0.0])
        target[2] = self.table_top + height
        q = self.solve_ik(target, top_down_orientation(yaw), q_seed=READY_JOINTS)
        self.move_joints(q)

    # -- gripper ------------------------------------------------------------------------------

    def set_aperture(self, aperture: float, *, seconds: float = 0.6) -> float:
        """Drive the fingers to a total opening (clipped to 0-8 cm) and wait; returns the reached opening."""
        aperture = float(np.clip(aperture, 0.0, MAX_APERTURE_M))
        self._finger_target = aperture / 2
        self._command(self._q_cmd)
        self._step(max(1, round(seconds / self.world.time_step)))
        return self.aperture()

    def open_gripper(self) -> float:
        """Open fully; returns the reached opening."""
        return self.set_aperture(MAX_APERTURE_M)

    def close_gripper(self, *, seconds: float = 0.8) -> float:
        """Close with the grip force (stops on whatever is between the fingers); returns the opening."""
        return self.set_aperture(0.0, seconds=seconds)

    # -- helpers for skills -------------------------------------------------------------------

    def hand_yaw_for(self, yaw: float, position: Sequence[float]) -> float:
        """Of the two hand yaws ``yaw`` and ``yaw + pi`` (the closed hand is symmetric), the one nearer neutral.

        For a top-down hand the wrist angle is about ``q7 = q1 - yaw + pi/4``, with ``q1`` the bearing of
        the point from the base; neutral (``q7 = 0``, mid-range) is the bearing plus 45 degrees. Staying
        within 90 degrees of it keeps the wrist at least 1.4 rad from its limits.
        """
        rel = np.asarray(position, dtype=float) - self.base_position
        neutral = math.atan2(rel[1], rel[0]) + math.pi / 4
        d = (yaw - neutral + math.pi) % (2 * math.pi) - math.pi
        if abs(d) > math.pi / 2:
            yaw += math.pi
        return (yaw + math.pi) % (2 * math.pi) - math.pi

    def transit(self, pos: Sequence[float], orn: Sequence[float], *, min_fingertip_z: float) -> MoveResult:
        """Move at height: a straight line when the IK can follow it, else a joint-space move.

        Both the start and the goal must keep the fingertips above ``min_fingertip_z`` (lift first):
        a joint-space move sweeps whatever lies below the hand.
        """
        here, _ = self.fk(self._q_cmd)
        for z in (here[2], pos[2]):
            if z - FINGERTIP_BELOW_TCP_M < min_fingertip_z - 1e-6:
                raise MotionError(
                    ErrorCode.collision,
                    f"transit at fingertip height {z - FINGERTIP_BELOW_TCP_M:.3f} m is below the safe "
                    f"{min_fingertip_z:.3f} m; lift before moving across the table",
                )
        try:
            return self.move_linear(pos, orn, speed=TRANSIT_SPEED)
        except MotionError as exc:
            if exc.code is not ErrorCode.ik_failure:
                raise
        q = self.solve_ik(pos, orn, q_seed=self._q_cmd)
        return self.move_joints(q)

    def tcp_for_fingertip(self, fingertip: Sequence[float]) -> np.ndarray:
        """Tool centre point that puts the fingertip bottoms (hand pointing down) at ``fingertip``."""
        return np.asarray(fingertip, dtype=float) + np.array([0.0, 0.0, FINGERTIP_BELOW_TCP_M])


__all__ = [
    "ARM_JOINT_NAMES",
    "FINGERTIP_BELOW_TCP_M",
    "FINGER_CENTER_Z_M",
    "FINGER_HALF_EXTENTS_M",
    "HOME_JOINTS",
    "MAX_APERTURE_M",
    "PANDA_URDF",
    "READY_JOINTS",
    "TCP_LINK_NAME",
    "Arm",
    "MotionError",
    "MoveResult",
    "closing_axis",
    "top_down_orientation",
]
