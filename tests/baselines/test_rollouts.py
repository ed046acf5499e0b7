"""The twin's poke rollouts: deterministic whatever the chunking, blocked starts detected, served over HTTP."""

from __future__ import annotations

import math

from fastapi.testclient import TestClient

from adaptpnp.benchmarks import get
from adaptpnp.contracts.rollouts import PokeAction, RelativePoke, RolloutRequest, RolloutResult
from services.twin.app import create_app
from services.twin.rollouts import InlineRolloutRunner, RolloutWorldCache, rollout_all
from services.twin.settings import TwinSettings
from services.twin.world_cache import WORLDS


def _box_request(chunk_size: int) -> RolloutRequest:
    scene = get("box").make_scene(2000)
    x, y, _ = scene.objects[0].pose.position
    top = scene.table.height
    push = PokeAction(start=(x - 0.13, y), heading=0.0, length=0.08, tip_z=top + 0.01)
    turn = PokeAction(start=(x + 0.03, y - 0.12), heading=math.pi / 2, length=0.06, tip_z=top + 0.01)
    on_top = PokeAction(start=(x, y), heading=0.0, length=0.05, tip_z=top + 0.01)  # inside the box: blocked
    sequences = [[push], [turn, push], [on_top, push], [push, turn]]
    return RolloutRequest(scene=scene, sequences=sequences, chunk_size=chunk_size)


def test_rollouts_do_not_depend_on_chunking_and_flag_blocked_starts() -> None:
    one = rollout_all(_box_request(1), InlineRolloutRunner(RolloutWorldCache(1)))
    four = rollout_all(_box_request(4), InlineRolloutRunner(RolloutWorldCache(1)))
    assert one.chunks == 4 and four.chunks == 1
    assert [o.model_dump() for o in one.outcomes] == [o.model_dump() for o in four.outcomes]
    start = _box_request(1).scene.objects[0].pose.position
    moved = one.outcomes[0].poses[0]["box"].position
    assert moved[0] - start[0] > 0.02 and abs(moved[1] - start[1]) < 0.02  # pushed along +x
    assert one.outcomes[2].blocked == [True, False]
    assert one.outcomes[2].poses[0]["box"].position == start  # a blocked poke moved nothing
    assert one.outcomes[2].poses[1] == one.outcomes[0].poses[0]  # ... so the next one does what it alone does


def test_rollouts_endpoint_and_the_sampler_cache_untouched() -> None:
    before = len(WORLDS)
    client = TestClient(create_app(TwinSettings(mode="inline")))
    r = client.post("/v1/rollouts", json=_box_request(2).model_dump(mode="json"))
    assert r.status_code == 200, r.text
    result = RolloutResult.model_validate(r.json())
    assert len(result.outcomes) == 4 and result.chunks == 2
    assert len(WORLDS) == before  # rollouts build their own worlds (with the pusher), not the sampler's
    bad = _box_request(2).model_dump(mode="json")
    bad["object_poses"] = {"ghost": {"position": [0, 0, 0]}}
    r = client.post("/v1/rollouts", json=bad)
    assert r.status_code == 422 and "ghost" in r.json()["detail"]


def test_relative_pokes_are_placed_where_the_object_is_and_unknown_anchors_refused() -> None:
    scene = get("box").make_scene(2000)
    rel = RelativePoke(object="box", heading=0.0, offset=0.0, depth=0.04, height=0.4)
    request = RolloutRequest(scene=scene, sequences=[[rel, rel], [rel]], chunk_size=1)
    one = rollout_all(request, InlineRolloutRunner(RolloutWorldCache(1)))
    both = rollout_all(request.model_copy(update={"chunk_size": 2}), InlineRolloutRunner(RolloutWorldCache(1)))
    assert [o.model_dump() for o in one.outcomes] == [o.model_dump() for o in both.outcomes]
    first, second = one.outcomes[0].actions
    assert first == rel.resolve(scene, {})  # the first at the start poses (the scene's here)
    assert second == rel.resolve(scene, one.outcomes[0].poses[0])  # the second where the first left the box
    assert second.start[0] - first.start[0] > 0.02  # ... which is further along +x
    assert one.outcomes[1].poses[0] == one.outcomes[0].poses[0]
    client = TestClient(create_app(TwinSettings(mode="inline")))
    bad = request.model_dump(mode="json")
    bad["sequences"][0][0]["object"] = "ghost"
    r = client.post("/v1/rollouts", json=bad)
    assert r.status_code == 422 and "ghost" in r.json()["detail"]
