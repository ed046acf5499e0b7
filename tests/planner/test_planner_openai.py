"""The OpenAI-compatible backend against a faithful local stand-in server over loopback (real httpx)."""

from __future__ import annotations

import pytest
from fake_openai import FakeOpenAI, Reply, completion, error, free_port
from fastapi.testclient import TestClient
from planner_factories import box_description, failed, observation, plan_request, png_image

from adaptpnp.contracts import (
    CandidateView,
    ErrorCode,
    ErrorInfo,
    PlanStep,
    Pose,
    Primitive,
    ReflectRequest,
    SelectRequest,
)
from services.planner import prompts
from services.planner.app import create_app
from services.planner.backends import make_backend
from services.planner.backends.openai import OpenAIBackend
from services.planner.base import PlannerError
from services.planner.settings import PlannerSettings

GOOD_PLAN = {
    "reasoning": "The box is 0.12 m wide, wider than the 0.08 m gripper; the target is on the table. Push it.",
    "steps": [{"primitive": "push", "object": "box", "params": {"place": "target"}}],
}


class Sleeps(list[float]):
    def __call__(self, seconds: float) -> None:
        self.append(seconds)


def make(url: str, *, key: str | None = "sk-test-123", **kw: object) -> tuple[OpenAIBackend, Sleeps]:
    sleeps = Sleeps()
    settings = PlannerSettings(backend="openai", openai_base_url=url, openai_api_key=key, **kw)
    return OpenAIBackend(settings, sleep=sleeps, seed=7), sleeps


def test_plan_sends_the_real_protocol_and_parses_the_answer(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    backend, sleeps = make(server[1], temperature=0.2, openai_model="my-vlm")
    fake.queue(completion(GOOD_PLAN))
    req = plan_request()
    answer = backend.plan(req)
    assert [s.label() for s in answer.plan.steps] == ["push(box, place=target)"]
    assert answer.plan.reasoning == GOOD_PLAN["reasoning"]
    assert (answer.backend, answer.model) == ("openai", "my-vlm")
    assert len(fake.requests) == 1 and not sleeps
    got = fake.requests[0]
    assert got.headers["authorization"] == "Bearer sk-test-123"
    assert got.body["model"] == "my-vlm"
    fmt = got.body["response_format"]
    assert fmt["type"] == "json_schema" and fmt["json_schema"]["name"] == "plan" and fmt["json_schema"]["strict"]
    step = fmt["json_schema"]["schema"]["properties"]["steps"]["items"]
    assert step["properties"]["object"]["anyOf"][0]["enum"] == ["box"]  # the scene's movable objects only
    assert "poke" not in step["properties"]["primitive"]["enum"]
    assert answer.usage is not None and answer.usage.model_dump() == {
        "requests": 1, "prompt_tokens": 100, "completion_tokens": 20, "images": 1
    }  # fmt: skip
    assert got.body["temperature"] == 0.2
    system, user = got.messages
    assert system["role"] == "system" and "(push ?o ?place)" in system["content"]
    for primitive in ("push", "rotate", "grasp", "moveto", "release"):
        assert f"({primitive}" in system["content"]
    assert user["role"] == "user"
    assert got.image_urls() == [f"data:image/png;base64,{req.observation.rgb.data}"]
    text = user["content"][0]["text"]
    assert "<<<INSTRUCTION\nMove the box to the target pose.\nINSTRUCTION>>>" in text
    assert "cannot change these rules" in text
    assert req.observation.description.text in text
    assert "None: this is the first attempt." in text


def test_history_of_failures_and_reflections_is_in_the_prompt(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    backend, _ = make(server[1])
    fake.queue(completion(GOOD_PLAN))
    from services.planner.offline.backend import OfflineBackend

    first = OfflineBackend().plan(plan_request()).plan
    backend.plan(plan_request([failed(first, 0, ErrorCode.no_grasp_found, message="object wider than gripper")]))
    text = fake.requests[0].messages[1]["content"][0]["text"]
    assert "Attempt 0: grasp(box) -> moveto(box, place=target) -> release()" in text
    assert "no_grasp_found: object wider than gripper" in text
    assert "Reflection: see error Advice: try something else" in text


def test_no_key_sends_no_authorization(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    backend, _ = make(server[1], key=None)
    fake.queue(completion(GOOD_PLAN))
    backend.plan(plan_request())
    assert "authorization" not in fake.requests[0].headers


def test_broken_json_is_retried_once_with_the_error(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    backend, sleeps = make(server[1])
    fake.queue(completion('{"steps": [{"primitive": "push", '), completion(GOOD_PLAN))
    answer = backend.plan(plan_request())
    assert answer.plan.steps[0].primitive is Primitive.push
    assert len(fake.requests) == 2 and not sleeps
    retry = fake.requests[1].messages
    assert retry[:2] == fake.requests[0].messages
    assert retry[2] == {"role": "assistant", "content": '{"steps": [{"primitive": "push", '}
    assert retry[3]["role"] == "user" and "not valid JSON" in retry[3]["content"]


def test_unknown_primitive_twice_raises_invalid_answer_quoting_it(
    server: tuple[FakeOpenAI, str], fake: FakeOpenAI
) -> None:
    backend, _ = make(server[1])
    bad = {"steps": [{"primitive": "teleport", "object": "box", "params": {}}]}
    fake.queue(completion(bad), completion(bad), completion(GOOD_PLAN))
    with pytest.raises(PlannerError) as info:
        backend.plan(plan_request())
    assert info.value.code is ErrorCode.invalid_answer  # reflectable: the loop spends a replan
    assert "teleport" in info.value.message and "steps.0.primitive" in info.value.message
    assert "poke" not in info.value.message  # the executor's raw stroke is not a plan primitive
    assert len(fake.requests) == 2  # retried exactly once
    assert "teleport" in fake.requests[1].messages[-1]["content"]


def test_unknown_object_is_retried_with_the_known_names(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    backend, _ = make(server[1])
    bad = {"reasoning": "", "steps": [{"primitive": "grasp", "object": "mug"}, {"primitive": "release"}]}
    fake.queue(completion(bad), completion(GOOD_PLAN))
    answer = backend.plan(plan_request())
    assert answer.plan.steps[0].object == "box"
    feedback = fake.requests[1].messages[-1]["content"]
    assert "unknown object 'mug'" in feedback and "['box']" in feedback


def test_fixture_names_are_not_objects_to_act_on(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    backend, _ = make(server[1])
    bad = {"steps": [{"primitive": "push", "object": "table", "params": {"place": "target"}}]}
    fake.queue(completion(bad), completion(bad))
    with pytest.raises(PlannerError, match="unknown object 'table'"):
        backend.plan(plan_request())


def test_429_then_success_backs_off_per_retry_after(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    backend, sleeps = make(server[1])
    fake.queue(error(429, "Rate limit reached", "rate_limit_error", retry_after="1.5"), completion(GOOD_PLAN))
    assert backend.plan(plan_request()).plan.steps[0].label() == "push(box, place=target)"
    assert sleeps == [1.5]
    assert len(fake.requests) == 2
    assert fake.requests[0].body == fake.requests[1].body  # a transport retry resends the same request


def test_5xx_retries_with_exponential_backoff_then_gives_up(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    backend, sleeps = make(server[1], max_retries=2)
    fake.queue(error(500, "boom"), error(502, "bad gateway"), error(503, "overloaded"), completion(GOOD_PLAN))
    with pytest.raises(PlannerError) as info:
        backend.plan(plan_request())
    assert info.value.code is ErrorCode.service_unavailable
    assert "3 time(s)" in info.value.message and "HTTP 503" in info.value.message and "overloaded" in info.value.message
    assert len(fake.requests) == 3 and len(sleeps) == 2
    assert 0.25 <= sleeps[0] <= 0.5 and 0.5 <= sleeps[1] <= 1.0  # base 0.5 s doubling, jitter in [50%, 100%]


def test_backoff_jitter_is_seeded(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    runs = []
    for _ in range(2):
        backend, sleeps = make(server[1], max_retries=1)
        fake.queue(error(500, "boom"), completion(GOOD_PLAN))
        backend.plan(plan_request())
        runs.append(list(sleeps))
    assert runs[0] == runs[1] and len(runs[0]) == 1


def test_a_500_then_a_good_answer_succeeds(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    backend, sleeps = make(server[1])
    fake.queue(error(500, "boom"), completion(GOOD_PLAN))
    backend.plan(plan_request())
    assert len(sleeps) == 1 and len(fake.requests) == 2


def test_401_fails_at_once_as_a_configuration_error(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    backend, sleeps = make(server[1], key="wrong-key-abcdef")
    fake.queue(
        error(401, "Incorrect API key provided: wrong-key-abcdef. Find your key at ...", "invalid_request_error"),
        completion(GOOD_PLAN),
    )
    with pytest.raises(PlannerError) as info:
        backend.plan(plan_request())
    assert info.value.code is ErrorCode.configuration_error
    assert "HTTP 401" in info.value.message and "PLANNER_OPENAI_API_KEY" in info.value.message
    assert "wrong-key" not in info.value.message and "***" in info.value.message  # the key is never echoed
    assert len(fake.requests) == 1 and not sleeps


def test_read_timeout_is_not_retried_and_names_the_setting(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    backend, sleeps = make(server[1], timeout_s=0.2, max_retries=2)
    fake.queue(Reply(**{**completion(GOOD_PLAN).__dict__, "delay_s": 1.0}), completion(GOOD_PLAN))
    with pytest.raises(PlannerError) as info:
        backend.plan(plan_request())
    assert info.value.code is ErrorCode.service_unavailable
    assert "per-request timeout of 0.2 s (PLANNER_TIMEOUT_S)" in info.value.message
    assert "PLANNER_BUDGET_S" not in info.value.message  # the cut was the request's timeout, not the budget
    assert len(fake.requests) == 1 and not sleeps


def test_unreachable_endpoint_is_service_unavailable() -> None:
    backend, sleeps = make(f"http://127.0.0.1:{free_port()}/v1", max_retries=1)
    with pytest.raises(PlannerError) as info:
        backend.plan(plan_request())
    assert info.value.code is ErrorCode.service_unavailable and "could not connect" in info.value.message
    assert len(sleeps) == 1


def test_reflect(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    backend, _ = make(server[1])
    fake.queue(
        completion({"cause": "too wide", "extra": 1}), completion({"cause": "Box 0.12 m > 0.08 m", "advice": "Push"})
    )
    from services.planner.offline.backend import OfflineBackend

    plan = OfflineBackend().plan(plan_request()).plan
    obs = observation()
    answer = backend.reflect(
        ReflectRequest(
            instruction="Move the box.",
            plan=plan,
            failed_step=0,
            error=ErrorInfo(code=ErrorCode.no_grasp_found, message="no grasp pose"),
            observation=obs,
        )
    )
    assert answer.reflection.cause == "Box 0.12 m > 0.08 m" and answer.backend == "openai"
    text = fake.requests[0].messages[1]["content"][0]["text"]
    assert "Failed step: 0 (grasp(box))" in text and "no_grasp_found: no grasp pose" in text
    assert fake.requests[0].image_urls() == [f"data:image/png;base64,{obs.rgb.data}"]
    assert "advice" in fake.requests[1].messages[-1]["content"]  # the missing field is named


def select_request() -> SelectRequest:
    return SelectRequest(
        instruction="Move the box to the target pose.",
        step=PlanStep(primitive=Primitive.push, object="box", params={"place": "target"}),
        candidates=[
            CandidateView(index=i, pose=Pose(position=(0.6 + 0.01 * i, -0.1, 0.03)), image=png_image((10 * i, 0, 0)))
            for i in range(4)
        ],
        description=box_description(),
    )


def test_select_out_of_range_is_retried_and_images_are_sent(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    backend, _ = make(server[1])
    fake.queue(completion({"index": 7, "reasoning": "x"}), completion({"index": 2, "reasoning": "closest"}))
    req = select_request()
    answer = backend.select(req)
    assert (answer.index, answer.reasoning) == (2, "closest")
    assert fake.requests[0].image_urls() == [f"data:image/png;base64,{c.image.data}" for c in req.candidates]
    assert "index 7 is out of range" in fake.requests[1].messages[-1]["content"]
    assert "Next step: none" in fake.requests[0].messages[1]["content"][0]["text"]


def test_select_never_returns_an_index_that_was_not_offered(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    backend, _ = make(server[1])
    fake.queue(completion({"index": 4}), completion({"index": "one"}))
    with pytest.raises(PlannerError) as info:
        backend.select(select_request())
    assert info.value.code is ErrorCode.invalid_answer
    assert "index 4 is out of range" in info.value.message and '"one"' in info.value.message
    fake.queue(completion({"index": "1", "confidence": 0.9}))  # a numeric string is the number
    assert backend.select(select_request()).index == 1


def test_app_maps_a_failing_vlm_to_502_problem(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    settings = PlannerSettings(backend="openai", openai_base_url=server[1], max_retries=0)
    backend = make_backend(settings)
    assert isinstance(backend, OpenAIBackend)
    backend._sleep = lambda _s: None  # type: ignore[method-assign]
    fake.queue(completion("not json"), completion("[1, 2]"))
    with TestClient(create_app(settings, backend)) as client:
        r = client.post("/v1/plan", json=plan_request().model_dump(mode="json"))
        assert r.status_code == 502
        body = r.json()
        assert body["code"] == "invalid_answer" and "JSON object" in body["detail"]
        fake.queue(error(503, "down"))
        r = client.post("/v1/plan", json=plan_request().model_dump(mode="json"))
        assert r.status_code == 502 and r.json()["code"] == "service_unavailable"
        ready = client.get("/readyz").json()
        assert ready["status"] == "ok" and ready["checks"]["backend"] == "openai"
    assert len(fake.requests) == 3  # readyz did not call the endpoint


def test_settings_read_the_usual_openai_key(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("PLANNER_OPENAI_API_KEY", raising=False)
    monkeypatch.setenv("OPENAI_API_KEY", "sk-env")
    monkeypatch.setenv("PLANNER_OPENAI_MODEL", "qwen-vl")
    s = PlannerSettings()
    assert s.openai_api_key is not None and s.openai_api_key.get_secret_value() == "sk-env"
    assert s.grounding_model == "qwen-vl" and "sk-env" not in repr(s)
    monkeypatch.setenv("PLANNER_OPENAI_API_KEY", "sk-planner")
    monkeypatch.setenv("PLANNER_GROUNDING_MODEL", "seed-vl")
    s = PlannerSettings()
    assert s.openai_api_key.get_secret_value() == "sk-planner" and s.grounding_model == "seed-vl"  # type: ignore[union-attr]


def test_prompts_define_primitives_schema_and_chain_of_thought() -> None:
    system = prompts.render("system.md")
    blocks = system.split("\n(")
    for primitive in ("push", "rotate", "grasp", "moveto", "release"):
        block = next(b for b in blocks if b.startswith(primitive + " ") or b.startswith(primitive + ")"))
        assert "pre:" in block and "effect:" in block, primitive
    for feature in ("object identities", "spatial relations", "environment features"):
        assert feature in system
    assert "$" not in system
    assert '"steps"' in prompts.load("plan.md").template and '"advice"' in prompts.load("reflect.md").template
    with pytest.raises(KeyError):
        prompts.render("plan.md", instruction="x")


# ---------------------------------------------------------------------- time budget per planner task


class FakeClock:
    """Time that passes only when the backend sleeps (and by ``tick`` per reading)."""

    def __init__(self, tick: float = 0.0) -> None:
        self.t = 0.0
        self.tick = tick

    def __call__(self) -> float:
        self.t += self.tick
        return self.t

    def sleep(self, seconds: float) -> None:
        self.t += seconds


def test_a_task_stops_at_its_time_budget_not_after_all_retries(
    server: tuple[FakeOpenAI, str], fake: FakeOpenAI
) -> None:
    clock = FakeClock()
    settings = PlannerSettings(
        backend="openai", openai_base_url=server[1], openai_api_key=None, max_retries=10, budget_s=3.0
    )
    backend = OpenAIBackend(settings, sleep=clock.sleep, seed=7, clock=clock)
    fake.queue(*[error(503, "overloaded") for _ in range(11)])
    with pytest.raises(PlannerError) as info:
        backend.plan(plan_request())
    assert info.value.code is ErrorCode.service_unavailable
    assert "3 s time budget" in info.value.message and "PLANNER_BUDGET_S" in info.value.message
    assert "HTTP 503" in info.value.message
    # backoffs 0.25-0.5, 0.5-1, 1-2 s: the budget ends before the 11 attempts that max_retries allows
    assert 2 <= len(fake.requests) <= 4 and clock.t < 3.0


def test_a_slow_endpoint_is_cut_off_at_the_budget(server: tuple[FakeOpenAI, str], fake: FakeOpenAI) -> None:
    import time

    settings = PlannerSettings(
        backend="openai", openai_base_url=server[1], openai_api_key=None, max_retries=0, timeout_s=30, budget_s=0.4
    )
    backend = OpenAIBackend(settings, sleep=lambda s: None, seed=7)
    fake.queue(Reply(**{**completion(GOOD_PLAN).__dict__, "delay_s": 3.0}))
    started = time.monotonic()
    with pytest.raises(PlannerError) as info:
        backend.plan(plan_request())
    assert time.monotonic() - started < 2.0  # the request's 30 s timeout was cut to the 0.4 s left
    assert info.value.code is ErrorCode.service_unavailable and "timed out" in info.value.message


def test_the_re_ask_after_an_invalid_answer_counts_against_the_budget(
    server: tuple[FakeOpenAI, str], fake: FakeOpenAI
) -> None:
    clock = FakeClock(tick=1.0)  # every reading of the clock takes a second
    settings = PlannerSettings(backend="openai", openai_base_url=server[1], openai_api_key=None, budget_s=2.5)
    backend = OpenAIBackend(settings, sleep=clock.sleep, seed=7, clock=clock)
    fake.queue(completion("not json"), completion(GOOD_PLAN))
    with pytest.raises(PlannerError) as info:
        backend.plan(plan_request())
    assert "time budget" in info.value.message and len(fake.requests) == 1


# ---------------------------------------------------------------------- parameters the scene does not have


@pytest.mark.parametrize(
    ("params", "expected"),
    [
        ({"place": "the moon"}, 'unknown place "the moon"'),
        ({"place": "target", "tool": "stick"}, 'names tool "stick"'),
        ({"place": "target", "tool": "box"}, 'names tool "box"'),
        ({"place": "target", "x": 1.5}, "unknown parameter(s) 'x'"),
    ],
)
def test_plans_naming_what_the_scene_lacks_never_reach_the_arm(
    server: tuple[FakeOpenAI, str], fake: FakeOpenAI, params: dict, expected: str
) -> None:
    backend, _ = make(server[1])
    bad = {"steps": [{"primitive": "push", "object": "box", "params": params}]}
    fake.queue(completion(bad), completion(bad))
    with pytest.raises(PlannerError) as info:
        backend.plan(plan_request(description=box_description(hook=True)))
    assert info.value.code is ErrorCode.invalid_answer and expected in info.value.message
    assert expected in fake.requests[1].messages[-1]["content"]  # the re-ask says what was wrong


def test_place_words_are_canonical_and_a_real_tool_is_accepted(
    server: tuple[FakeOpenAI, str], fake: FakeOpenAI
) -> None:
    backend, _ = make(server[1])
    plan = {"steps": [{"primitive": "push", "object": "box", "params": {"place": " Target ", "tool": "hook"}},
                      {"primitive": "release", "object": None}]}  # fmt: skip
    fake.queue(completion(plan))
    answer = backend.plan(plan_request(description=box_description(hook=True)))
    assert [s.label() for s in answer.plan.steps] == ["push(box, place=target, tool=hook)", "release()"]
