"""Contact dynamics beyond lateral friction: rolling and spinning friction and restitution reach pybullet and act.

The defaults (0) are what every benchmark scene had before these fields existed.
"""

from __future__ import annotations

import math

import pybullet as p
import pytest

from adaptpnp.benchmarks.box import make_scene
from adaptpnp.contracts.common import Pose
from adaptpnp.contracts.scene import ObjectSpec, SceneSpec, Shape
from adaptpnp.geometry import quat_from_axis_angle
from adaptpnp.sim.world import World

#: A 6 cm cylinder lying on its side along world y (it rolls along x), on the Box task's table.
ROLLER = ObjectSpec(
    name="roller",
    shape=Shape.cylinder,
    size=(0.06, 0.06, 0.12),
    mass=0.3,
    pose=Pose(position=(0.5, 0.25, 0.03), orientation=quat_from_axis_angle((1.0, 0.0, 0.0), math.pi / 2)),
)


def scene_with(obj: ObjectSpec, **table: float) -> SceneSpec:
    spec = make_scene(0)
    data = spec.model_dump()
    data["objects"] = [*data["objects"], obj.model_dump()]
    data["table"] = {**data["table"], **table}
    return SceneSpec.model_validate(data)


def test_the_spec_values_are_what_pybullet_simulates() -> None:
    obj = ROLLER.model_copy(update={"rolling_friction": 0.002, "spinning_friction": 0.003, "restitution": 0.4})
    with World(scene_with(obj, rolling_friction=0.001, restitution=0.5)) as world:
        info = p.getDynamicsInfo(world.body_id("roller"), -1, physicsClientId=world.client)
        assert info[5] == pytest.approx(0.4) and info[6] == pytest.approx(0.002) and info[7] == pytest.approx(0.003)
        table = p.getDynamicsInfo(world.table_id, -1, physicsClientId=world.client)
        assert table[5] == pytest.approx(0.5) and table[6] == pytest.approx(0.001)
        box = p.getDynamicsInfo(world.body_id("box"), -1, physicsClientId=world.client)
        assert (box[5], box[6], box[7]) == (0.0, 0.0, 0.0)  # the defaults: as before


def rolled(rolling_friction: float) -> float:
    """How far (m) the roller, set rolling at 1 m/s, travels in 1.5 s."""
    obj = ROLLER.model_copy(update={"rolling_friction": rolling_friction})
    with World(scene_with(obj)) as world:
        bid = world.body_id("roller")
        start = world.get_pose("roller").position
        p.resetBaseVelocity(bid, (1.0, 0.0, 0.0), (0.0, 1.0 / 0.03, 0.0), physicsClientId=world.client)
        world.step(int(1.5 * 240))
        end = world.get_pose("roller").position
        return math.dist(start[:2], end[:2])


def test_rolling_friction_stops_a_rolling_cylinder() -> None:
    free, damped = rolled(0.0), rolled(0.02)  # combined 0.02 x 0.5 (the table's friction): about 2 m/s^2
    assert free > 0.3  # rolls on (off the table's far end, in fact: it is 1.5 m of rolling)
    assert damped < free / 3


def bounce(restitution: float) -> float:
    """The highest (m) a box dropped from 10 cm rises again after it first meets the table."""
    box = ObjectSpec(name="drop", size=(0.05, 0.05, 0.05), mass=0.2, pose=Pose(position=(0.5, 0.25, 0.125)))
    obj = box.model_copy(update={"restitution": restitution})
    with World(scene_with(obj, restitution=restitution)) as world:
        hit, peak = False, 0.0
        for _ in range(240):
            world.step()
            z = world.get_pose("drop").position[2] - 0.025
            if not hit and world.contact_points("drop", "table"):
                hit = True
            elif hit:
                peak = max(peak, z)
        return peak


def test_restitution_bounces_and_the_default_does_not() -> None:
    assert bounce(0.0) < 0.003
    assert bounce(0.8) > 0.02
