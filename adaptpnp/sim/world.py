"""A pybullet world built from a scene spec: the physics core shared by the twin and the executor.

The twin uses it as is (objects and terrain, no arm); the executor adds the arm on top
(``services.executor.arm``). Every call passes ``physicsClientId`` explicitly, so one
process may own several worlds.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pybullet as p

from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import BodySpec, ObjectSpec, SceneSpec, Shape, TableSpec

#: Physics settings the feasibility study found reliable (1/240 s, 50 solver iterations).
TIME_STEP_S = 1.0 / 240.0
SOLVER_ITERATIONS = 50
TABLE_NAME = "table"


class World:
    """One pybullet DIRECT client holding the table, fixtures and movable objects of a scene."""

    def __init__(
        self,
        spec: SceneSpec,
        *,
        time_step: float = TIME_STEP_S,
        solver_iterations: int = SOLVER_ITERATIONS,
        enable_sleeping: bool = False,
    ) -> None:
        self.spec = spec
        self.time_step = time_step
        self.client = p.connect(p.DIRECT)
        self.sim_time = 0.0
        cid = self.client
        p.resetSimulation(physicsClientId=cid)
        p.setGravity(0, 0, -9.81, physicsClientId=cid)
        p.setPhysicsEngineParameter(
            fixedTimeStep=time_step,
            numSolverIterations=solver_iterations,
            numSubSteps=0,
            physicsClientId=cid,
        )
        self.body_ids: dict[str, int] = {}
        self.table_id = self._build_table()
        self.body_ids[TABLE_NAME] = self.table_id
        for fixture in spec.fixtures:
            self.body_ids[fixture.name] = self._build_body(fixture, mass=0.0)
        for obj in spec.objects:
            bid = self._build_body(obj, mass=obj.mass)
            self.body_ids[obj.name] = bid
            if enable_sleeping:
                p.changeDynamics(bid, -1, activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING, physicsClientId=cid)
        self.object_names = [o.name for o in spec.objects]

    # -- building -----------------------------------------------------------------------------

    def _build_table(self) -> int:
        t = self.spec.table
        half = [t.size[0] / 2, t.size[1] / 2, t.thickness / 2]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.client)
        vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half, rgbaColor=(0.78, 0.66, 0.5, 1), physicsClientId=self.client
        )
        bid = p.createMultiBody(
            0.0,
            col,
            vis,
            basePosition=(t.center[0], t.center[1], t.height - t.thickness / 2),
            physicsClientId=self.client,
        )
        self._contact_dynamics(bid, t)
        return bid

    def _build_body(self, body: BodySpec, *, mass: float) -> int:
        cid = self.client
        if body.parts is not None:
            col, vis = self._compound_shapes(body)
        elif body.mesh is not None:
            from adaptpnp.assets import mesh_files

            m = body.mesh
            visual, collision = mesh_files(m.asset, m.vertices, m.faces, m.scale)
            # contact: the V-HACD convex pieces (pybullet makes one convex hull per object of the OBJ file)
            col = p.createCollisionShape(p.GEOM_MESH, fileName=collision, physicsClientId=cid)
            vis = p.createVisualShape(p.GEOM_MESH, fileName=visual, rgbaColor=body.color, physicsClientId=cid)
        elif body.shape is Shape.cylinder:
            radius, height = body.size[0] / 2, body.size[2]
            col = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=height, physicsClientId=cid)
            vis = p.createVisualShape(
                p.GEOM_CYLINDER, radius=radius, length=height, rgbaColor=body.color, physicsClientId=cid
            )
        else:
            half = [s / 2 for s in body.size]
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=body.color, physicsClientId=cid)
        bid = p.createMultiBody(
            mass,
            col,
            vis,
            basePosition=body.pose.position,
            baseOrientation=body.pose.orientation,
            physicsClientId=cid,
        )
        self._contact_dynamics(bid, body)
        return bid

    def _contact_dynamics(self, bid: int, spec: TableSpec | BodySpec) -> None:
        """The spec's lateral, spinning and rolling friction and restitution on body ``bid``."""
        p.changeDynamics(
            bid,
            -1,
            lateralFriction=spec.friction,
            spinningFriction=spec.spinning_friction,
            rollingFriction=spec.rolling_friction,
            restitution=spec.restitution,
            physicsClientId=self.client,
        )

    def _compound_shapes(self, body: BodySpec) -> tuple[int, int]:
        """Collision and visual shape arrays of a compound body.

        Its centre of mass stays at the body origin (the bounding-box centre): pybullet reports a base's
        pose at its inertial frame, and the body pose must stay the frame the spec describes.
        """
        cid = self.client
        parts = body.parts or []
        halves = [[s / 2 for s in part.size] for part in parts]
        positions = [list(part.pose.position) for part in parts]
        orientations = [list(part.pose.orientation) for part in parts]
        col = p.createCollisionShapeArray(
            shapeTypes=[p.GEOM_BOX] * len(parts),
            halfExtents=halves,
            collisionFramePositions=positions,
            collisionFrameOrientations=orientations,
            physicsClientId=cid,
        )
        vis = p.createVisualShapeArray(
            shapeTypes=[p.GEOM_BOX] * len(parts),
            halfExtents=halves,
            rgbaColors=[list(body.color)] * len(parts),
            visualFramePositions=positions,
            visualFrameOrientations=orientations,
            physicsClientId=cid,
        )
        return col, vis

    # -- state --------------------------------------------------------------------------------

    def body_id(self, name: str) -> int:
        """pybullet id of a named body; ``KeyError`` naming the known bodies otherwise."""
        try:
            return self.body_ids[name]
        except KeyError:
            raise KeyError(f"no body {name!r}; the scene has {', '.join(self.body_ids)}") from None

    def object_spec(self, name: str) -> ObjectSpec:
        """Spec of a movable object."""
        return self.spec.object(name)

    def get_pose(self, name: str) -> Pose:
        """Current pose of a body."""
        pos, orn = p.getBasePositionAndOrientation(self.body_id(name), physicsClientId=self.client)
        return Pose(position=pos, orientation=orn)

    def set_pose(self, name: str, pose: Pose) -> None:
        """Teleport a body and zero its velocity (wakes it if sleeping)."""
        bid = self.body_id(name)
        p.resetBasePositionAndOrientation(bid, pose.position, pose.orientation, physicsClientId=self.client)
        p.resetBaseVelocity(bid, (0, 0, 0), (0, 0, 0), physicsClientId=self.client)
        p.changeDynamics(bid, -1, activationState=p.ACTIVATION_STATE_WAKE_UP, physicsClientId=self.client)

    def object_poses(self) -> dict[str, Pose]:
        """Poses of every movable object."""
        return {name: self.get_pose(name) for name in self.object_names}

    def set_object_poses(self, poses: dict[str, Pose]) -> None:
        """Teleport the listed movable objects; ``KeyError`` for names that are not movable objects."""
        for name, pose in poses.items():
            if name not in self.object_names:
                raise KeyError(f"{name!r} is not a movable object; movable: {', '.join(self.object_names)}")
            self.set_pose(name, pose)

    def velocity(self, name: str) -> tuple[float, float]:
        """Linear and angular speed of a body (m/s, rad/s)."""
        lin, ang = p.getBaseVelocity(self.body_id(name), physicsClientId=self.client)
        return float(np.linalg.norm(lin)), float(np.linalg.norm(ang))

    def step(self, n: int = 1) -> None:
        """Advance the simulation ``n`` fixed steps."""
        for _ in range(n):
            p.stepSimulation(physicsClientId=self.client)
        self.sim_time += n * self.time_step

    def settle(
        self,
        names: list[str] | None = None,
        *,
        lin_tol: float = 0.005,
        ang_tol: float = math.radians(3.0),
        window: int = 24,
        max_steps: int = 480,
    ) -> bool:
        """Step until every named body moved slower than the thresholds for ``window`` steps; False if never."""
        names = names if names is not None else self.object_names
        calm = 0
        for _ in range(max_steps):
            self.step()
            if all(v[0] < lin_tol and v[1] < ang_tol for v in (self.velocity(n) for n in names)):
                calm += 1
                if calm >= window:
                    return True
            else:
                calm = 0
        return False

    def contact_points(self, a: str, b: str | None = None) -> list[tuple]:
        """Current contact points of body ``a`` (with ``b`` only, when given), after the last step."""
        kwargs = {"bodyB": self.body_id(b)} if b is not None else {}
        return list(p.getContactPoints(bodyA=self.body_id(a), physicsClientId=self.client, **kwargs))

    def closest_points(self, a: str, b: str, distance: float = 0.0) -> list[tuple]:
        """Closest points between bodies ``a`` and ``b`` within ``distance`` (negative distance: penetration)."""
        return list(
            p.getClosestPoints(self.body_id(a), self.body_id(b), distance=distance, physicsClientId=self.client)
        )

    @contextmanager
    def saved_state(self) -> Iterator[int]:
        """Save the world, yield the state id, restore and always remove it (saved states leak otherwise)."""
        sid = p.saveState(physicsClientId=self.client)
        try:
            yield sid
        finally:
            p.restoreState(stateId=sid, physicsClientId=self.client)
            p.removeState(sid, physicsClientId=self.client)

    def close(self) -> None:
        """Disconnect the client."""
        if self.client >= 0:
            try:
                p.disconnect(physicsClientId=self.client)
            finally:
                self.client = -1

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
