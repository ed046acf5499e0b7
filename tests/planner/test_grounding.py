"""Region reasoning and 2D grounding (``POST /v1/ground``): the offline rules and the OpenAI-compatible backend."""

from __future__ import annotations

import base64
import io
import math
from collections.abc import Iterator

import numpy as np
import pytest
from fake_openai import FakeOpenAI, completion
from fastapi.testclient import TestClient
from PIL import Image

from adaptpnp.benchmarks.common import default_camera, default_top_camera
from adaptpnp.camera import project, projection_matrix, view_matrix
from adaptpnp.contracts import (
    CameraInfo,
    EncodedImage,
    ErrorCode,
    ObjectDescription,
    Observation,
    ObservationView,
    PlanStep,
    Pose,
    Problem,
    SceneDescription,
)
from adaptpnp.contracts.grounding import GroundRequest, GroundResponse
from adaptpnp.contracts.scene import CameraSpec
from adaptpnp.geometry import quat_from_yaw
from services.planner.app import create_app
from services.planner.backends.openai import OpenAIBackend
from services.planner.base import GENERIC_PLACES, PlannerError, known_places
from services.planner.offline.backend import OfflineBackend
from services.planner.offline.grounding import (
    EDGE_INSET_M,
    FIXTURE_CLEARANCE_M,
    PLACES,
    REACH_M,
    TOWARD_MIN_FRACTION,
    offline_ground,
)
from services.planner.settings import PlannerSettings

CAMERA = default_camera()
TOP = default_top_camera()
CARD = (0.15, 0.10, 0.01)


def body(name: str, role: str, size, position, yaw_deg: float = 0.0) -> ObjectDescription:  # type: ignore[no-untyped-def]
    return ObjectDescription(
        name=name, role=role, shape="box", size_m=size, position=position, yaw_deg=yaw_deg, upright=True
    )


def describe(
    card_xy: tuple[float, float] = (0.45, 0.40),
    card_yaw_deg: float = 0.0,
    fixtures: list[ObjectDescription] | None = None,
    target_xy: tuple[float, float] | None = (0.55, -0.10),
) -> SceneDescription:
    bodies = [
        body("table", "table", (1.0, 1.2, 0.05), (0.5, 0.0, -0.025)),
        body("card", "object", CARD, (*card_xy, CARD[2] / 2), card_yaw_deg),
        *(fixtures or []),
    ]
    target = None
    if target_xy is not None:
        target = Pose(position=(*target_xy, CARD[2] / 2), orientation=quat_from_yaw(0.3))
    return SceneDescription(
        text="A table top at z=0.000 m spans x 0.00 to 1.00 m and y -0.60 to 0.60 m; "
        "the robot base stands at (0.00, 0.00). Movable object 'card'.",
        bodies=bodies,
        table_top_z=0.0,
        table_bounds=(0.0, 1.0, -0.6, 0.6),
        target_object="card",
        target_pose=target,
        gripper_max_aperture_m=0.08,
    )


def png(width: int = 640, height: int = 480) -> EncodedImage:
    buf = io.BytesIO()
    Image.new("RGB", (width, height), (120, 120, 120)).save(buf, format="PNG")
    return EncodedImage(width=width, height=height, data=base64.b64encode(buf.getvalue()).decode())


def info(camera: CameraSpec) -> CameraInfo:
    return CameraInfo(
        intrinsics=camera.intrinsics,
        extrinsics=camera.extrinsics,
        view_matrix=view_matrix(camera.extrinsics),
        projection_matrix=projection_matrix(camera.intrinsics),
    )


def observe(  # type: ignore[no-untyped-def]
    description: SceneDescription,
    camera: CameraSpec = CAMERA,
    image: EncodedImage | None = None,
    top: CameraSpec | None = TOP,
):
    """An observation as the benchmark's executor gives it: the oblique view and, unless top is None, the top one."""
    poses = {b.name: Pose(position=b.position, orientation=quat_from_yaw(math.radians(b.yaw_deg)))
             for b in description.bodies if b.role == "object"}  # fmt: skip
    k = camera.intrinsics
    top_view = (
        None if top is None else ObservationView(rgb=png(top.intrinsics.width, top.intrinsics.height), camera=info(top))
    )
    return Observation(
        rgb=image or png(k.width, k.height),
        camera=info(camera),
        top=top_view,
        object_poses=poses,
        description=description,
    )


def request(place: str, description: SceneDescription | None = None, **kw: object) -> GroundRequest:
    step = PlanStep(primitive="push", object="card", params={"place": place})
    return GroundRequest(
        instruction="Move the card to the target.", step=step, observation=observe(description or describe(), **kw)
    )


def ground(place: str, description: SceneDescription | None = None) -> GroundResponse:
    return OfflineBackend().ground(request(place, description))


def assert_pixel_is_projected_anchor(answer: GroundResponse) -> None:
    assert answer.anchor is not None
    camera = TOP if answer.view == "top" else CAMERA
    u, v, depth = project(answer.anchor, camera)[0]
    assert answer.pixel == pytest.approx((u, v), abs=1e-9) and depth > 0
    k = camera.intrinsics
    assert 0 <= answer.pixel[0] <= k.width - 1 and 0 <= answer.pixel[1] <= k.height - 1


# ------------------------------------------------------------------------- offline region reasoning


def test_offline_place_words_are_the_generic_ones() -> None:
    assert set(PLACES) == set(GENERIC_PLACES)


def test_nearest_table_edge_is_the_edge_point_across_from_the_centre_inset_on_the_top() -> None:
    answer = ground("nearest table edge")  # card at y = 0.40: the +y edge (0.20 m) is nearest
    assert answer.anchor == pytest.approx((0.45, 0.6 - EDGE_INSET_M, 0.0))
    assert "nearest table edge" in answer.region and "+y" in answer.region
    assert (answer.backend, answer.place) == ("offline", "nearest table edge")
    assert_pixel_is_projected_anchor(answer)
    # the other sides
    assert ground("nearest table edge", describe(card_xy=(0.85, 0.0))).anchor == pytest.approx(
        (1.0 - EDGE_INSET_M, 0.0, 0.0)
    )
    assert ground("nearest table edge", describe(card_xy=(0.4, -0.5))).anchor == pytest.approx(
        (0.4, -0.6 + EDGE_INSET_M, 0.0)
    )


def test_nearest_table_edge_skips_the_edge_the_arm_stands_at() -> None:
    # 0.12 m from the -x edge, but the arm's base is on that edge: the next nearest (+y, 0.25 m) is chosen
    answer = ground("nearest table edge", describe(card_xy=(0.12, 0.35)))
    assert answer.anchor == pytest.approx((0.12, 0.6 - EDGE_INSET_M, 0.0))
    assert "arm stands" in answer.reasoning


def test_named_fixture_anchor_is_its_foot_on_the_face_toward_the_object() -> None:
    wall = body("wall", "fixture", (0.04, 0.40, 0.10), (0.75, 0.30, 0.05))
    answer = ground("wall", describe(card_xy=(0.50, 0.35), fixtures=[wall]))
    # the wall's -x face is at x = 0.73; the anchor is 1 cm in front of it, across from the card, at table height
    assert answer.anchor == pytest.approx((0.73 - FIXTURE_CLEARANCE_M, 0.35, 0.0))
    assert "wall" in answer.region and "-x face" in answer.region
    assert_pixel_is_projected_anchor(answer)


def test_fixture_footprint_follows_its_heading() -> None:
    ramp = body("ramp", "fixture", (0.30, 0.10, 0.06), (0.50, -0.30, 0.03), yaw_deg=90.0)
    # turned 90 degrees: its x extent (0.30 m) runs along world y; the card is beyond its +x end (world +y... no: -y)
    answer = ground("ramp", describe(card_xy=(0.50, 0.05), fixtures=[ramp]))
    assert answer.anchor == pytest.approx((0.50, -0.15 + FIXTURE_CLEARANCE_M, 0.0))
    tilted = body("ramp", "fixture", (0.30, 0.10, 0.06), (0.50, -0.30, 0.03), yaw_deg=45.0)
    a = ground("ramp", describe(card_xy=(0.80, 0.0), fixtures=[tilted])).anchor
    # the anchor lies FIXTURE_CLEARANCE_M outside the rotated rectangle
    c, s = math.cos(math.radians(45)), math.sin(math.radians(45))
    dx, dy = a[0] - 0.50, a[1] + 0.30
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    outside = math.hypot(max(abs(lx) - 0.15, 0.0), max(abs(ly) - 0.05, 0.0))
    assert outside == pytest.approx(FIXTURE_CLEARANCE_M, abs=1e-9)


def test_nearest_fixture_picks_the_nearest_footprint() -> None:
    near = body("shelf", "fixture", (0.30, 0.05, 0.2), (0.45, 0.55, 0.1))
    far = body("wall", "fixture", (0.05, 0.30, 0.1), (0.90, 0.40, 0.05))
    answer = ground("nearest fixture", describe(card_xy=(0.45, 0.40), fixtures=[far, near]))
    assert "shelf" in answer.region
    assert answer.anchor == pytest.approx((0.45, 0.525 - FIXTURE_CLEARANCE_M, 0.0))


def test_toward_target_is_part_way_and_inside_the_reach() -> None:
    # the card is far out (1.10 m from the base), half way is still out of reach (0.82 m); the target is near
    answer = ground("toward target", describe(card_xy=(0.95, 0.55), target_xy=(0.55, 0.10)))
    x, y, z = answer.anchor
    start, end = np.array([0.95, 0.55]), np.array([0.55, 0.10])
    assert math.hypot(*(start + TOWARD_MIN_FRACTION * (end - start))) > REACH_M
    t = float(np.dot(np.array([x, y]) - start, end - start) / np.dot(end - start, end - start))
    assert TOWARD_MIN_FRACTION <= t <= 1.0 and z == 0.0
    assert np.linalg.norm(start + t * (end - start) - np.array([x, y])) < 1e-9  # on the segment
    assert math.hypot(x, y) <= REACH_M + 1e-9
    assert math.hypot(*(start + (t - 0.02) * (end - start))) > REACH_M  # the first such point
    # already within reach: half way
    near = ground("toward target", describe(card_xy=(0.40, 0.30), target_xy=(0.60, -0.10)))
    assert near.anchor == pytest.approx((0.50, 0.10, 0.0))
    assert_pixel_is_projected_anchor(near)


def test_target_grounds_to_the_target_on_the_table_top() -> None:
    answer = ground("target")
    assert answer.anchor == pytest.approx((0.55, -0.10, 0.0))
    assert_pixel_is_projected_anchor(answer)


def test_place_words_are_normalised_and_fixture_names_are_known() -> None:
    wall = body("wall", "fixture", (0.04, 0.40, 0.10), (0.75, 0.30, 0.05))
    d = describe(fixtures=[wall])
    assert known_places(d) == [*GENERIC_PLACES, "wall"]
    assert ground("  Nearest  Table Edge ", d).anchor == ground("nearest table edge", d).anchor


@pytest.mark.parametrize(
    ("place", "description", "words"),
    [
        ("behind the sofa", describe(), ["unknown place word", "nearest table edge", "toward target"]),
        ("nearest fixture", describe(), ["no fixtures", "has none"]),
        ("ramp", describe(), ["unknown place word 'ramp'"]),
        ("toward target", describe(target_xy=None), ["needs a target"]),
    ],
)
def test_places_that_cannot_be_grounded_are_invalid_requests(place, description, words) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(PlannerError) as info:
        ground(place, description)
    assert info.value.code is ErrorCode.invalid_request
    assert any(w in info.value.message for w in words), info.value.message


def test_a_region_out_of_the_cameras_view_is_an_invalid_request() -> None:
    narrow = default_camera()
    narrow = CameraSpec(intrinsics=narrow.intrinsics.model_copy(update={"fx": 900.0, "fy": 900.0}),
                        extrinsics=narrow.extrinsics)  # fmt: skip
    with pytest.raises(PlannerError) as info:
        OfflineBackend().ground(request("nearest table edge", camera=narrow, top=None))
    assert info.value.code is ErrorCode.invalid_request and "not in the camera's view" in info.value.message
    # with the top view beside it, the anchor the narrow view misses is grounded there
    answer = OfflineBackend().ground(request("nearest table edge", camera=narrow))
    assert answer.view == "top" and answer.pixel == pytest.approx(tuple(project(answer.anchor, TOP)[0][:2]))


def test_an_anchor_a_fixture_hides_is_grounded_in_the_top_view_and_refused_without_it() -> None:
    # the scene camera looks from +x; a 10 cm wall at x = 0.75 hides the table just on the robot's side of it
    wall = body("wall", "fixture", (0.04, 0.40, 0.10), (0.75, 0.30, 0.05))
    d = describe(card_xy=(0.45, 0.30), fixtures=[wall])
    answer = OfflineBackend().ground(request("wall", d))
    assert answer.view == "top" and "top view" in answer.reasoning
    assert_pixel_is_projected_anchor(answer)
    with pytest.raises(PlannerError) as info:
        OfflineBackend().ground(request("wall", d, top=None))
    assert "hidden behind 'wall'" in info.value.message and "top_camera" in info.value.message


def test_offline_ground_is_reusable_by_other_backends() -> None:
    answer = offline_ground(request("nearest table edge"), backend="oracle")
    assert answer.backend == "oracle" and answer.anchor == ground("nearest table edge").anchor


# ------------------------------------------------------------------------------------ HTTP route


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(PlannerSettings(backend="offline")), raise_server_exceptions=False) as c:
        yield c


def test_ground_route_answers_a_pixel_inside_the_image(client: TestClient) -> None:
    r = client.post("/v1/ground", json=request("nearest table edge").model_dump(mode="json"))
    assert r.status_code == 200, r.text
    answer = GroundResponse.model_validate(r.json())
    assert answer == ground("nearest table edge")


def test_ground_route_unknown_place_word_is_422_naming_the_known_words(client: TestClient) -> None:
    wall = body("wall", "fixture", (0.04, 0.40, 0.10), (0.75, 0.30, 0.05))
    r = client.post("/v1/ground", json=request("under the rug", describe(fixtures=[wall])).model_dump(mode="json"))
    assert r.status_code == 422, r.text
    problem = Problem.model_validate(r.json())
    assert problem.code is ErrorCode.invalid_request
    for word in [*GENERIC_PLACES, "wall", "under the rug"]:
        assert word in problem.detail


def test_ground_route_rejects_a_backend_pixel_outside_the_image() -> None:
    class Wild(OfflineBackend):
        def ground(self, request: GroundRequest) -> GroundResponse:
            return super().ground(request).model_copy(update={"pixel": (700.0, 10.0)})

    with TestClient(create_app(backend=Wild()), raise_server_exceptions=False) as c:
        r = c.post("/v1/ground", json=request("target").model_dump(mode="json"))
    assert r.status_code == 502 and Problem.model_validate(r.json()).code is ErrorCode.planner_error
    assert "outside the 640x480 image of the 'scene' view" in r.json()["detail"]


# ------------------------------------------------------------------------ OpenAI-compatible backend


def vlm(url: str) -> OpenAIBackend:
    settings = PlannerSettings(
        backend="openai", openai_base_url=url, openai_model="planner-vlm", grounding_model="pointer-vlm"
    )
    return OpenAIBackend(settings, sleep=lambda s: None, seed=1)


#: A pixel of the scene view on the table top near its +y edge.
EDGE_PIXEL = [round(float(c), 1) for c in project((0.45, 0.55, 0.0), CAMERA)[0][:2]]
GOOD = {"reasoning": "the card is near the right edge", "region": "the nearest table edge to the card",
        "pixel": EDGE_PIXEL}  # fmt: skip


def test_openai_ground_asks_the_grounding_model_with_the_image(server, fake: FakeOpenAI) -> None:  # type: ignore[no-untyped-def]
    fake.queue(completion(GOOD, model="pointer-vlm"))
    req = request("nearest table edge")
    answer = vlm(server[1]).ground(req)
    assert answer.pixel == tuple(EDGE_PIXEL) and answer.region == GOOD["region"] and answer.anchor is None
    assert answer.view == "scene"
    assert (answer.backend, answer.model, answer.place) == ("openai", "pointer-vlm", "nearest table edge")
    (got,) = fake.requests
    assert got.body["model"] == "pointer-vlm" and got.body["response_format"]["json_schema"]["name"] == "grounding"
    assert req.observation.top is not None
    assert got.image_urls() == [
        f"data:image/png;base64,{i.data}" for i in (req.observation.rgb, req.observation.top.rgb)
    ]
    text = got.messages[-1]["content"][0]["text"]
    assert '"nearest table edge"' in text and "640 x 480" in text and "0 to 639" in text and "$" not in text
    assert "'top' view" in text and got.body["response_format"]["json_schema"]["schema"]["properties"]["view"]


def test_openai_ground_may_point_into_the_top_view(server, fake: FakeOpenAI) -> None:  # type: ignore[no-untyped-def]
    top_pixel = [round(float(c), 1) for c in project((0.45, 0.55, 0.0), TOP)[0][:2]]
    fake.queue(completion({**GOOD, "pixel": top_pixel, "view": "top"}))
    answer = vlm(server[1]).ground(request("nearest table edge"))
    assert answer.view == "top" and answer.pixel == tuple(top_pixel)
    # an observation without the top view: pointing into it is an invalid answer, re-asked once
    fake.queue(completion({**GOOD, "view": "top"}), completion(GOOD))
    answer = vlm(server[1]).ground(request("nearest table edge", top=None))
    assert answer.view == "scene" and "only scene were sent" in fake.requests[-1].messages[-1]["content"]


def test_openai_ground_retries_once_on_a_pixel_outside_the_image(server, fake: FakeOpenAI) -> None:  # type: ignore[no-untyped-def]
    fake.queue(completion({**GOOD, "pixel": [640, 100]}), completion(GOOD))
    answer = vlm(server[1]).ground(request("nearest table edge"))
    assert answer.pixel == tuple(EDGE_PIXEL)
    assert len(fake.requests) == 2
    retry = fake.requests[1].messages[-1]["content"]
    assert "outside the 640x480 image" in retry and fake.requests[1].body["model"] == "pointer-vlm"


def test_openai_ground_rejects_a_pixel_off_the_workspace(server, fake: FakeOpenAI) -> None:  # type: ignore[no-untyped-def]
    # a pixel inside the image whose ray meets the table plane at y = -0.70 m, off the 1.2 m wide table
    u, v, _ = project((0.5, -0.70, 0.0), CAMERA)[0]
    assert 0 <= u <= 639 and 0 <= v <= 479
    fake.queue(completion({**GOOD, "pixel": [float(u), float(v)]}), completion(GOOD))
    answer = vlm(server[1]).ground(request("nearest table edge"))
    assert answer.pixel == tuple(float(c) for c in GOOD["pixel"])
    retry = fake.requests[1].messages[-1]["content"]
    assert "outside the workspace" in retry and "y -0.60..0.60" in retry
    # twice off the workspace: a clear failure, nothing reaches the gateway
    fake.queue(completion({**GOOD, "pixel": [float(u), float(v)]}), completion({**GOOD, "pixel": [float(u), float(v)]}))
    with pytest.raises(PlannerError) as info:
        vlm(server[1]).ground(request("nearest table edge"))
    assert info.value.code is ErrorCode.invalid_answer and "outside the workspace" in info.value.message


@pytest.mark.parametrize(
    "bad",
    [
        "not json",
        {"region": "edge", "pixel": [1.0]},
        {"region": "edge", "pixel": ["a", 2]},
        {"pixel": [10, 10]},
        {"region": "edge", "pixel": [-1, 10]},
    ],
)
def test_openai_ground_fails_after_two_bad_answers(server, fake: FakeOpenAI, bad) -> None:  # type: ignore[no-untyped-def]
    fake.queue(completion(bad), completion(bad))
    with pytest.raises(PlannerError) as info:
        vlm(server[1]).ground(request("nearest table edge"))
    assert info.value.code is ErrorCode.invalid_answer and "pointer-vlm" in info.value.message
    assert "invalid grounding twice" in info.value.message and len(fake.requests) == 2


def test_openai_ground_rejects_unknown_place_words_without_calling_the_model(server, fake: FakeOpenAI) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(PlannerError) as info:
        vlm(server[1]).ground(request("somewhere nice"))
    assert info.value.code is ErrorCode.invalid_request and "nearest table edge" in info.value.message
    assert fake.requests == []


def test_openai_ground_scales_a_pixel_of_a_smaller_image_to_the_camera(server, fake: FakeOpenAI) -> None:  # type: ignore[no-untyped-def]
    fake.queue(completion({**GOOD, "pixel": [EDGE_PIXEL[0] / 4, EDGE_PIXEL[1] / 4]}))
    answer = vlm(server[1]).ground(request("nearest table edge", image=png(160, 120)))
    assert answer.pixel == pytest.approx(tuple(EDGE_PIXEL))
    assert "160 x 120" in fake.requests[0].messages[-1]["content"][0]["text"]


def test_openai_ground_over_http_through_the_app(server, fake: FakeOpenAI) -> None:  # type: ignore[no-untyped-def]
    fake.queue(completion(GOOD))
    with TestClient(create_app(backend=vlm(server[1])), raise_server_exceptions=False) as c:
        r = c.post("/v1/ground", json=request("nearest table edge").model_dump(mode="json"))
    assert r.status_code == 200, r.text
    assert GroundResponse.model_validate(r.json()).pixel == tuple(EDGE_PIXEL)


def test_a_backend_without_its_own_grounding_grounds_from_the_description() -> None:
    class PlanOnly:
        name = "plans-only"

    with TestClient(create_app(backend=PlanOnly()), raise_server_exceptions=False) as c:  # type: ignore[arg-type]
        r = c.post("/v1/ground", json=request("nearest table edge").model_dump(mode="json"))
    assert r.status_code == 200, r.text
    answer = GroundResponse.model_validate(r.json())
    assert answer.backend == "plans-only" and answer.anchor == ground("nearest table edge").anchor


def test_a_thin_body_over_the_anchor_is_tolerated_a_tall_one_is_not() -> None:
    # one view only; a 2 mm plate 1.2 cm above the table at the wall's foot (like a chamfer): the sight line meets
    # it within 3 cm of the anchor, so the back-projection lands close enough and the place is grounded
    wall = body("wall", "fixture", (0.04, 0.40, 0.05), (0.30, 0.30, 0.025))
    plate = body("plate", "fixture", (0.05, 0.40, 0.002), (0.345, 0.30, 0.012))
    d = describe(card_xy=(0.45, 0.30), fixtures=[wall, plate])
    answer = OfflineBackend().ground(request("wall", d, top=None))
    assert answer.view == "scene" and "'plate' is in the way" in answer.reasoning
    # a 10 cm block in front of the foot hides it by far more than 3 cm: refused
    block = body("block", "fixture", (0.04, 0.40, 0.10), (0.40, 0.30, 0.05))
    d = describe(card_xy=(0.6, 0.30), fixtures=[wall, block])
    with pytest.raises(PlannerError) as info:
        OfflineBackend().ground(request("wall", d, top=None))
    assert "hidden behind" in info.value.message
