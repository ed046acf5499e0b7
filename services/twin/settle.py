"""Settle-and-filter: each candidate placed in a pybullet world of the scene (no arm), simulated until it rests, and
classified by the feasibility filter.

A candidate is simulated until every movable object's linear and angular speeds stay under thresholds for a window,
with a step cap (:class:`~services.twin.types.SettleParams`). It is feasible with its settled pose, or rejected with
one reason, checked in this order (:data:`~services.twin.types.REJECTION_REASONS`):

``interpenetrating``
    At placement, more than 2 mm into the table or another movable object; or into a fixture and still so after
    being lifted along +z in 5 mm steps up to 10 cm.
``fell_off``
    Its centre dropped below the top of the lowest support, or below the table top without touching a fixture.
``unsettled``
    Never came to rest within the step cap.
``outside_workspace``
    Settled with its centre neither over the table nor over a fixture it touches.
``toppled``
    Left its resting face (the body's up direction turned more than 10 degrees) without touching a fixture.
``disturbed``
    Another movable object was knocked more than 1 cm or turned more than 5 degrees.

Between candidates the world is reset by teleporting (:meth:`TwinWorld.place_all`): every movable body is parked
far apart, one collision pass drops their contact manifolds and with them the solver's warm start, then all are
placed again. Contact pairs are sorted (``deterministicOverlappingPairs``) instead of coming in the broadphase's
order, which depends on what was simulated before. So a candidate's outcome is bit for bit the same in a fresh
world, after any other candidates, in any process running the same pybullet build; across machines the stated
tolerance is 1e-6 m and 1e-6 rad. In a scene with several movable objects the others sleep while a candidate
settles; a candidate that wakes one is simulated again with all awake, so sleeping changes no outcome.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence

import pybullet as p

from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import SceneSpec
from adaptpnp.geometry import angle_between, quat_angle_acos, up_in_body
from adaptpnp.sim.world import World
from services.twin.scene import fixture_footprints, table_bounds
from services.twin.types import DEFAULT_SETTLE, Placement, SettleOutcome, SettleParams

# Parking spot of bodies during a reset: far below the table and far apart from each other.
_PARK_ORIGIN = (0.0, 0.0, -1000.0)
_PARK_SPACING_M = 50.0
#: Bullet's sleep threshold of movable bodies (sum of squared linear and angular speeds, SI): a sleeping
#: bystander that a candidate sets moving faster than 1 mm/s (or 1 mrad/s) wakes and stays awake.
_WAKE_MOTION = 1e-6
#: The threshold during the parked step of a reset: the one step a body told to sleep is still integrated
#: (falling, about 0.04 m/s) must not wake it up again.
_PARKED_SLEEP_MOTION = 1.0
#: The candidate's activation while it settles: awake, and never falling asleep.
_AWAKE = p.ACTIVATION_STATE_DISABLE_SLEEPING | p.ACTIVATION_STATE_WAKE_UP


class TwinWorld:
    """A cached pybullet world of one scene (no arm), with the candidate reset and settle loop.

    Not thread-safe by itself: hold :attr:`lock` around every use.
    """

    def __init__(self, spec: SceneSpec, *, sleeping: bool = True) -> None:
        self.spec = spec
        self.world = World(spec)
        self.lock = threading.Lock()
        self.object_ids = {name: self.world.body_id(name) for name in self.world.object_names}
        #: Bystanders (movable objects other than the candidate) sleep until something touches them; only
        #: worth it, and only used, with more than one movable object. See :meth:`place_all`.
        self.sleeping = sleeping and len(self.object_ids) > 1
        if self.sleeping:
            for bid in self.object_ids.values():
                p.changeDynamics(bid, -1, sleepThreshold=_WAKE_MOTION, physicsClientId=self.client)
        # Contact pairs sorted, not in the broadphase's history-dependent order: the solver then meets the contacts
        # in the same order whatever was simulated before (docs/twin.md, measurement notes).
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=self.client)
        others = ["table", *(f.name for f in spec.fixtures)]
        self.static_ids = [self.world.body_id(n) for n in others]
        self.table_id = self.world.body_id("table")
        self.fixture_ids = {f.name: self.world.body_id(f.name) for f in spec.fixtures}
        self.footprints = {f.name: f for f in fixture_footprints(spec)}
        self.bounds = table_bounds(spec)
        self.top = spec.table.height
        #: The lowest top of any support: below it an object has fallen off everything.
        self.lowest_top = min([self.top, *(f.top for f in self.footprints.values())])

    @property
    def client(self) -> int:
        """The pybullet client id (-1 once closed)."""
        return self.world.client

    def close(self) -> None:
        """Disconnect the pybullet client."""
        self.world.close()

    def place_all(
        self,
        poses: dict[str, tuple[Sequence[float], Sequence[float]]],
        active: str | None = None,
        *,
        asleep: bool = True,
    ) -> None:
        """Reset every movable object to a pose with zero velocity and no contact history.

        Parks all movable bodies far apart, runs one collision pass so Bullet drops their contact
        manifolds (and with them the solver's warm-start), then places them.

        With :attr:`sleeping` and ``asleep``, every object but ``active`` (the candidate) is put to
        sleep: Bullet integrates no sleeping body until an awake one touches it, so untouched bystanders
        cost nothing. Teleporting does not change a body's sleep state, so the candidate is woken
        explicitly and may never fall asleep itself. A
        body told to sleep while awake is integrated once more, so the reset runs two steps of the parked
        bodies (with a sleep threshold the falling bodies stay under) to have every bystander asleep
        whatever the candidate before it did to it. :meth:`evaluate` redoes a candidate that woke a
        bystander with ``asleep=False``: all awake, as without sleeping.
        """
        cid = self.client
        for i, bid in enumerate(self.object_ids.values()):
            park = (_PARK_ORIGIN[0] + _PARK_SPACING_M * i, _PARK_ORIGIN[1], _PARK_ORIGIN[2])
            p.resetBasePositionAndOrientation(bid, park, (0.0, 0.0, 0.0, 1.0), physicsClientId=cid)
        sleep = self.sleeping and asleep and active is not None
        if sleep:
            for name, bid in self.object_ids.items():
                if name == active:
                    p.changeDynamics(bid, -1, activationState=_AWAKE, physicsClientId=cid)
                else:
                    state = p.ACTIVATION_STATE_ENABLE_SLEEPING | p.ACTIVATION_STATE_WAKE_UP
                    p.changeDynamics(bid, -1, activationState=state, physicsClientId=cid)
                    p.changeDynamics(
                        bid,
                        -1,
                        activationState=p.ACTIVATION_STATE_SLEEP,
                        sleepThreshold=_PARKED_SLEEP_MOTION,
                        physicsClientId=cid,
                    )
            for _ in range(2):
                p.stepSimulation(physicsClientId=cid)
            for name, bid in self.object_ids.items():
                if name != active:
                    p.changeDynamics(bid, -1, sleepThreshold=_WAKE_MOTION, physicsClientId=cid)
        elif self.sleeping:  # every body awake again, and stepped once so Bullet sees it awake
            for bid in self.object_ids.values():
                p.changeDynamics(bid, -1, activationState=_AWAKE, physicsClientId=cid)
            p.stepSimulation(physicsClientId=cid)
        if not sleep:
            p.performCollisionDetection(physicsClientId=cid)
        for name, bid in self.object_ids.items():
            pos, orn = poses[name]
            p.resetBasePositionAndOrientation(bid, pos, orn, physicsClientId=cid)
            p.resetBaseVelocity(bid, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), physicsClientId=cid)
            if not sleep or name == active:
                p.changeDynamics(bid, -1, activationState=p.ACTIVATION_STATE_WAKE_UP, physicsClientId=cid)

    def penetration(self, name: str) -> float:
        """Deepest overlap (metres, positive) of a movable object with anything else, at the current poses."""
        return max(self.penetrations(name))

    def penetrations(self, name: str) -> tuple[float, float]:
        """Deepest overlap (metres, positive) of a movable object with (the table or another movable object,
        a fixture), at the current poses."""
        cid = self.client
        bid = self.object_ids[name]
        hard, fixture = 0.0, 0.0
        fixture_ids = set(self.fixture_ids.values())
        others = self.static_ids + [b for n, b in self.object_ids.items() if n != name]
        for other in others:
            for pt in p.getClosestPoints(bid, other, distance=0.0, physicsClientId=cid):
                depth = -float(pt[8])
                if other in fixture_ids:
                    fixture = max(fixture, depth)
                else:
                    hard = max(hard, depth)
        return hard, fixture

    def lift_clear(self, name: str, placement: Placement, params: SettleParams) -> float | None:
        """Lift an object that overlaps a fixture along +z in steps until clear of everything.

        Returns the lift (0 when it was clear where placed), or ``None`` when it overlaps the table or
        another movable object, or is still in a fixture after ``lift_max_m``.
        """
        cid = self.client
        bid = self.object_ids[name]
        x, y, z = placement.position
        n_steps = round(params.lift_max_m / params.lift_step_m)
        for i in range(n_steps + 1):
            lift = i * params.lift_step_m
            if i:
                p.resetBasePositionAndOrientation(bid, (x, y, z + lift), placement.orientation, physicsClientId=cid)
            hard, fixture = self.penetrations(name)
            if hard > params.penetration_m:
                return None
            if fixture <= params.penetration_m:
                return lift
        return None

    def fixture_contacts(self, name: str, params: SettleParams) -> list[str]:
        """Fixtures (not the table) within ``contact_m`` of a movable object, sorted by name."""
        cid = self.client
        bid = self.object_ids[name]
        return sorted(
            fname
            for fname, fid in self.fixture_ids.items()
            if p.getClosestPoints(bid, fid, distance=params.contact_m, physicsClientId=cid)
        )

    def touches_table(self, name: str, params: SettleParams) -> bool:
        """Whether a movable object is within ``contact_m`` of the table."""
        return bool(
            p.getClosestPoints(
                self.object_ids[name], self.table_id, distance=params.contact_m, physicsClientId=self.client
            )
        )

    def evaluate(
        self,
        name: str,
        placement: Placement,
        current: dict[str, Pose],
        params: SettleParams = DEFAULT_SETTLE,
    ) -> SettleOutcome:
        """Place one candidate among the other objects at their current poses, settle and classify it.

        With :attr:`sleeping`, the bystanders sleep; a candidate that set one moving (touched or not: Bullet
        also wakes bodies near a falling one) is simulated again with all awake, so the outcome is the one
        without sleeping. Sleeping saves time and changes no result (tests/twin/test_twin_correctness.py).
        """
        poses = {n: pose.as_tuple() for n, pose in current.items()}
        poses[name] = (placement.position, placement.orientation)
        if self.sleeping:
            outcome, woke = self._evaluate(name, placement, poses, params, asleep=True)
            if not woke:
                return outcome
        return self._evaluate(name, placement, poses, params, asleep=False)[0]

    def _evaluate(
        self,
        name: str,
        placement: Placement,
        poses: dict[str, tuple[Sequence[float], Sequence[float]]],
        params: SettleParams,
        *,
        asleep: bool,
    ) -> tuple[SettleOutcome, bool]:
        """One simulation of a candidate: its outcome, and whether a sleeping bystander was woken (moved)."""
        cid = self.client
        self.place_all(poses, active=name, asleep=asleep)
        sid = placement.sample_id
        lift = self.lift_clear(name, placement, params)
        if lift is None:
            return SettleOutcome(sample_id=sid, reason="interpenetrating"), False
        bystanders = [b for n, b in self.object_ids.items() if n != name]
        sleep = asleep and self.sleeping
        placed = [p.getBasePositionAndOrientation(b, physicsClientId=cid) for b in bystanders] if sleep else []

        bid = self.object_ids[name]
        # the candidate moves most: test it first; sleeping bystanders do not move (one that woke up and
        # did, had the candidate simulated again with all awake, below)
        ids = [bid] if sleep else [bid, *bystanders]
        lin2, ang2 = params.lin_tol**2, params.ang_tol**2
        fall_z = self.lowest_top - 0.05
        calm, steps, settled, fell = 0, 0, False, False
        while steps < params.max_steps:
            p.stepSimulation(physicsClientId=cid)
            steps += 1
            still = True
            for b in ids:
                lin, ang = p.getBaseVelocity(b, physicsClientId=cid)
                if (
                    lin[0] * lin[0] + lin[1] * lin[1] + lin[2] * lin[2] >= lin2
                    or ang[0] * ang[0] + ang[1] * ang[1] + ang[2] * ang[2] >= ang2
                ):
                    still = False
                    break
            if still:
                calm += 1
                if calm >= params.window:
                    settled = True
                    break
            else:
                calm = 0
                if steps % params.fall_check_every == 0:
                    z = p.getBasePositionAndOrientation(bid, physicsClientId=cid)[0][2]
                    if z < fall_z:
                        fell = True
                        break
        # a sleeping bystander is not integrated: it moved, by any amount, only if the candidate woke it
        if placed and any(
            p.getBasePositionAndOrientation(b, physicsClientId=cid) != q
            for b, q in zip(bystanders, placed, strict=True)
        ):
            return SettleOutcome(sample_id=sid, reason="unsettled"), True
        pos, orn = p.getBasePositionAndOrientation(bid, physicsClientId=cid)
        x0, x1, y0, y1 = self.bounds
        contacts = self.fixture_contacts(name, params)
        below_table = pos[2] < self.top
        if fell or pos[2] < self.lowest_top or (below_table and not contacts):
            return SettleOutcome(sample_id=sid, reason="fell_off", steps=steps, lift_m=lift), False
        if not settled:
            return SettleOutcome(sample_id=sid, reason="unsettled", steps=steps, lift_m=lift), False
        on_table = x0 <= pos[0] <= x1 and y0 <= pos[1] <= y1
        over_fixture = any(self.footprints[f].covers(pos[0], pos[1], params.contact_m) for f in contacts)
        if not (on_table or over_fixture):
            return SettleOutcome(sample_id=sid, reason="outside_workspace", steps=steps, lift_m=lift), False
        tilt = angle_between(up_in_body(orn), up_in_body(placement.orientation))
        if math.degrees(tilt) > params.topple_deg and not contacts:
            return SettleOutcome(sample_id=sid, reason="toppled", steps=steps, lift_m=lift), False
        for other, other_bid in self.object_ids.items():
            if other == name:
                continue
            opos, oorn = p.getBasePositionAndOrientation(other_bid, physicsClientId=cid)
            ref_pos, ref_orn = poses[other]
            moved = math.dist(opos, ref_pos)
            turned = math.degrees(quat_angle_acos(oorn, ref_orn))
            if moved > params.disturb_m or turned > params.disturb_deg:
                return SettleOutcome(sample_id=sid, reason="disturbed", steps=steps, lift_m=lift), False
        outcome = SettleOutcome(
            sample_id=sid, pose=Pose(position=pos, orientation=orn), steps=steps, contacts=contacts, lift_m=lift
        )
        return outcome, False
