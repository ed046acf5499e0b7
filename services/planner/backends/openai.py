"""A VLM backend over any OpenAI-compatible chat-completions endpoint (OpenAI, vLLM, Ollama, ...).

Every call is one ``POST {base_url}/chat/completions`` with a system prompt (the primitives, in a
PDDL-like style) and a user message of text plus images as ``data:image/png;base64`` URLs, asking
for a JSON object (``response_format={"type": "json_object"}``).

Failures are handled in two layers:

- transport: a 429, a 5xx, a timeout or a connection error is retried up to ``max_retries`` times
  with exponential backoff and jitter (seeded, sleep injectable), honouring a numeric
  ``Retry-After``; other 4xx answers fail at once. Exhausted retries raise
  ``PlannerError(service_unavailable)``.
- time: each planner task (one plan, reflection, selection or grounding answer) has a total budget
  ``budget_s`` over all its HTTP attempts, backoff sleeps and the re-ask; each request's timeout is
  cut to what is left and a backoff that would overrun it is not slept: the task fails at once with
  ``PlannerError(service_unavailable)`` saying how long it took (clock injectable).
- content: the answer is parsed as JSON and validated against the contract (a plan skeleton whose
  objects exist in the scene, with known parameters only: a known place word, a tool that is another
  movable object; a reflection; a candidate number that was offered; a pixel inside the image whose
  ray meets the table inside its bounds, for grounding, asked of the separate ``grounding_model``).
  Nothing the model names that the scene lacks, and no point off the workspace, reaches the arm. An invalid answer
  is retried once with the validation error appended as a user message; a second invalid answer
  raises ``PlannerError(planner_error)`` quoting what was wrong.
"""

from __future__ import annotations

import json
import logging
import math
import random
import re
import time
from collections.abc import Callable
from typing import Any, TypeVar

import httpx
from pydantic import ValidationError

from adaptpnp.camera import deproject
from adaptpnp.contracts import (
    AttemptRecord,
    EncodedImage,
    ErrorCode,
    InvalidPlanError,
    PlanRequest,
    PlanResponse,
    PlanSkeleton,
    PlanStep,
    Reflection,
    ReflectRequest,
    ReflectResponse,
    SceneDescription,
    SelectRequest,
    SelectResponse,
    check_plan,
)
from adaptpnp.contracts.grounding import GroundRequest, GroundResponse
from adaptpnp.contracts.scene import CameraSpec
from adaptpnp.geometry import yaw_of
from services.common.metrics import VLM_RETRIES, VLM_TOKENS
from services.planner import prompts
from services.planner.base import (
    GENERIC_PLACES,
    PlannerError,
    check_candidates,
    check_place,
    known_places,
    movable_object_names,
    normalise_place,
)
from services.planner.settings import PlannerSettings

log = logging.getLogger("adaptpnp.planner.openai")

T = TypeVar("T")

#: First backoff delay, seconds; doubles with every retry up to BACKOFF_CAP_S.
BACKOFF_BASE_S = 0.5
BACKOFF_CAP_S = 8.0
#: Longest Retry-After we honour, seconds.
RETRY_AFTER_CAP_S = 30.0
#: How much of a bad answer an error message quotes, characters.
QUOTE_CHARS = 300
#: Plan step parameters the system understands (any other is rejected, so the model learns the schema).
KNOWN_PARAMS: dict[str, str] = {
    "place": "where the step takes the object (a place word)",
    "tool": "a movable object to push or pull with (push only)",
    "contact": "'alternate' to push from another face",
    "approach": "'alternate' to grasp from another approach",
}
#: A grounded point may lie this far outside the table's bounds (a fixture's top edge seen obliquely), metres.
WORKSPACE_MARGIN_M = 0.05


class BudgetExceededError(Exception):
    """A planner task ran out of its time budget (raised inside the backend, reported as a PlannerError)."""


class InvalidAnswerError(ValueError):
    """The model's answer does not fit the contract; the message says what was wrong."""


def _quote(text: str) -> str:
    return repr(text if len(text) <= QUOTE_CHARS else text[:QUOTE_CHARS] + "...")


def _describe_validation(exc: ValidationError) -> str:
    parts = []
    for err in exc.errors()[:5]:
        loc = ".".join(str(p) for p in err.get("loc", ())) or "answer"
        got = err.get("input")
        got_text = f" (got {json.dumps(got, default=str)[:120]})" if not isinstance(got, dict) else ""
        parts.append(f"{loc}: {err.get('msg')}{got_text}")
    return "; ".join(parts)


def parse_json_object(content: str) -> dict[str, Any]:
    """The JSON object in a model answer (a surrounding ```json fence is tolerated)."""
    text = content.strip()
    fenced = re.fullmatch(r"```(?:json)?\s*(.*?)\s*```", text, flags=re.DOTALL)
    if fenced:
        text = fenced.group(1)
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InvalidAnswerError(
            f"the answer is not valid JSON ({exc.msg} at character {exc.pos}): {_quote(content)}"
        ) from None
    if not isinstance(value, dict):
        raise InvalidAnswerError(f"the answer must be a JSON object, got {type(value).__name__}: {_quote(content)}")
    return value


def validate_plan(content: str, description: SceneDescription) -> PlanSkeleton:
    """A plan skeleton from a model answer, checked against the scene's movable objects."""
    data = parse_json_object(content)
    if isinstance(data.get("plan"), dict) and "steps" not in data:
        data = {**data["plan"], **({"reasoning": data["reasoning"]} if "reasoning" in data else {})}
    if isinstance(data.get("reasoning"), list | dict):
        data["reasoning"] = json.dumps(data["reasoning"])
    try:
        plan = PlanSkeleton.model_validate(data)
    except ValidationError as exc:
        raise InvalidAnswerError(f"the plan does not fit the schema: {_describe_validation(exc)}") from None
    try:
        check_plan(plan, movable_object_names(description))
    except InvalidPlanError as exc:
        raise InvalidAnswerError(f"the plan is invalid: {exc}") from None
    return check_params(plan, description)


def check_params(plan: PlanSkeleton, description: SceneDescription) -> PlanSkeleton:
    """The plan with its place words in canonical form, or ``InvalidAnswerError`` naming an unknown parameter.

    Only :data:`KNOWN_PARAMS` are allowed; ``place`` must be a place word the scene grounds
    (:func:`known_places`); ``tool`` must be a movable object other than the one pushed, on a push.
    """
    objects = movable_object_names(description)
    places = known_places(description)
    steps = []
    for i, step in enumerate(plan.steps):
        params = dict(step.params)
        unknown = sorted(set(params) - set(KNOWN_PARAMS))
        if unknown:
            raise InvalidAnswerError(
                f"step {i} ({step.label()}) has unknown parameter(s) {', '.join(map(repr, unknown))}; the known "
                "ones are " + "; ".join(f"{k}: {v}" for k, v in KNOWN_PARAMS.items())
            )
        if "place" in params:
            raw = params["place"]
            place = normalise_place(raw) if isinstance(raw, str) else None
            if place not in places:
                raise InvalidAnswerError(
                    f"step {i} ({step.label()}) names unknown place {json.dumps(raw)}; the place words are: "
                    + ", ".join(places)
                )
            params["place"] = place
        if "tool" in params:
            tool = params["tool"]
            if step.primitive.value != "push":
                raise InvalidAnswerError(f"step {i} ({step.label()}): only a push takes a tool")
            if not isinstance(tool, str) or tool not in objects or tool == step.object:
                others = [o for o in objects if o != step.object]
                raise InvalidAnswerError(
                    f"step {i} ({step.label()}) names tool {json.dumps(tool)}, which is not another movable object "
                    f"of the scene; movable objects to use as a tool: {', '.join(others) or 'none'}"
                )
        steps.append(step.model_copy(update={"params": params}))
    return plan.model_copy(update={"steps": steps})


def ground_on_table(u: float, v: float, observation_camera: Any, description: SceneDescription) -> tuple[float, float]:
    """Where the ray through pixel (u, v) meets the table plane (x, y); ``InvalidAnswerError`` outside the table.

    ``observation_camera`` is the observation's :class:`CameraInfo` (intrinsics and camera-to-world extrinsics).
    A point more than :data:`WORKSPACE_MARGIN_M` outside the table's bounds, or a ray that never meets the
    table plane in front of the camera, is off the workspace.
    """
    camera = CameraSpec(intrinsics=observation_camera.intrinsics, extrinsics=observation_camera.extrinsics)
    origin = deproject(u, v, 0.0, camera)
    direction = deproject(u, v, 1.0, camera) - origin
    z = description.table_top_z
    if abs(direction[2]) < 1e-9 or (z - origin[2]) / direction[2] <= 0:
        raise InvalidAnswerError(f"pixel ({u:g}, {v:g}) looks above the horizon: its ray never meets the table")
    t = (z - origin[2]) / direction[2]
    x, y = float(origin[0] + t * direction[0]), float(origin[1] + t * direction[1])
    x0, x1, y0, y1 = description.table_bounds
    m = WORKSPACE_MARGIN_M
    if not (x0 - m <= x <= x1 + m and y0 - m <= y <= y1 + m):
        raise InvalidAnswerError(
            f"pixel ({u:g}, {v:g}) points at ({x:.3f}, {y:.3f}) m on the table plane, outside the workspace (the "
            f"table spans x {x0:.2f}..{x1:.2f}, y {y0:.2f}..{y1:.2f} m); pick a pixel on the table or a fixture"
        )
    return x, y


def validate_reflection(content: str) -> Reflection:
    """A reflection (cause and advice) from a model answer."""
    data = parse_json_object(content)
    if isinstance(data.get("reflection"), dict):
        data = data["reflection"]
    try:
        return Reflection.model_validate(data)
    except ValidationError as exc:
        raise InvalidAnswerError(f"the reflection does not fit the schema: {_describe_validation(exc)}") from None


def validate_selection(content: str, numbers: list[int]) -> tuple[int, str]:
    """The chosen candidate number (one of ``numbers``) and the reasoning from a model answer."""
    data = parse_json_object(content)
    index = data.get("index")
    if isinstance(index, bool) or not isinstance(index, int):
        if isinstance(index, float) and index.is_integer():
            index = int(index)
        else:
            raise InvalidAnswerError(f"'index' must be an integer candidate number, got {json.dumps(index)}")
    if index not in numbers:
        raise InvalidAnswerError(f"index {index} is out of range: the candidates are numbered {numbers}")
    reasoning = data.get("reasoning", "")
    return index, reasoning if isinstance(reasoning, str) else json.dumps(reasoning)


def validate_grounding(content: str, width: int, height: int) -> tuple[str, tuple[float, float], str]:
    """The region description, the pixel (u, v) inside a ``width`` x ``height`` image and the reasoning.

    The pixel may come as ``"pixel": [u, v]`` (asked for), ``"point": [u, v]`` or ``"u"``/``"v"`` keys.
    """
    data = parse_json_object(content)
    raw = data.get("pixel", data.get("point"))
    if raw is None and "u" in data and "v" in data:
        raw = [data["u"], data["v"]]
    if not isinstance(raw, list | tuple) or len(raw) != 2:
        raise InvalidAnswerError(f"'pixel' must be a list of two numbers [u, v], got {json.dumps(raw)}")
    pixel: list[float] = []
    for name, value in zip(("u", "v"), raw, strict=True):
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise InvalidAnswerError(f"pixel {name} must be a finite number, got {json.dumps(value)}")
        pixel.append(float(value))
    u, v = pixel
    if not (0 <= u <= width - 1 and 0 <= v <= height - 1):
        raise InvalidAnswerError(
            f"pixel ({u:g}, {v:g}) is outside the {width}x{height} image: u must be in 0..{width - 1} and v in "
            f"0..{height - 1}"
        )
    region = data.get("region", "")
    if not isinstance(region, str) or not region.strip():
        raise InvalidAnswerError(f"'region' must be a short description of the region, got {json.dumps(region)}")
    reasoning = data.get("reasoning", "")
    return region.strip(), (u, v), reasoning if isinstance(reasoning, str) else json.dumps(reasoning)


def _fmt(p: tuple[float, ...] | list[float]) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in p) + ")"


def target_text(d: SceneDescription) -> str:
    """The target in words."""
    if d.target_pose is not None:
        return (
            f"'{d.target_object}' at {_fmt(d.target_pose.position)} m, heading "
            f"{math.degrees(yaw_of(d.target_pose.orientation)):.0f} deg"
        )
    if d.target_region_center is not None:
        return f"'{d.target_object}' inside the region centred at {_fmt(d.target_region_center)} m"
    return f"'{d.target_object}' as the instruction says"


def history_text(history: list[AttemptRecord]) -> str:
    """Earlier attempts, their failures and reflections, one paragraph each."""
    if not history:
        return "None: this is the first attempt."
    out = []
    for a in history:
        plan = " -> ".join(s.label() for s in a.plan.steps)
        where = f" at step {a.failed_step}" if a.failed_step is not None else ""
        err = f"{a.error.code.value}: {a.error.message}" if a.error else "all steps ran but the goal was not met"
        text = f"- Attempt {a.attempt}: {plan}. Failed{where} ({err})."
        if a.reflection is not None:
            text += f" Reflection: {a.reflection.cause} Advice: {a.reflection.advice}"
        out.append(text)
    return "\n".join(out)


def _label(step: PlanStep | None) -> str:
    return step.label() if step is not None else "none (this is the last step)"


def image_part(image: EncodedImage) -> dict[str, Any]:
    """An OpenAI ``image_url`` content part carrying the PNG inline as a data URL."""
    return {"type": "image_url", "image_url": {"url": f"data:{image.media_type};base64,{image.data}"}}


class OpenAIBackend:
    """Planner, reflector and selector backed by an OpenAI-compatible multimodal chat model."""

    name = "openai"

    def __init__(
        self,
        settings: PlannerSettings,
        *,
        transport: httpx.BaseTransport | None = None,
        sleep: Callable[[float], None] = time.sleep,
        seed: int = 0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.settings = settings
        self._sleep = sleep
        self._clock = clock
        self._rng = random.Random(seed)
        timeout = httpx.Timeout(settings.timeout_s, connect=min(10.0, settings.timeout_s))
        self._client = httpx.Client(timeout=timeout, transport=transport)
        self._url = settings.openai_base_url.rstrip("/") + "/chat/completions"

    def close(self) -> None:
        """Close the HTTP connection pool."""
        self._client.close()

    # ------------------------------------------------------------------ requests

    def plan(self, request: PlanRequest) -> PlanResponse:
        d = request.observation.description
        text = prompts.render(
            "plan.md",
            instruction=request.instruction,
            scene_text=d.text,
            object_names=", ".join(movable_object_names(d)),
            target_object=d.target_object,
            target_text=target_text(d),
            aperture_m=f"{d.gripper_max_aperture_m:.3f}",
            history=history_text(request.history),
        )
        messages = self._messages([{"type": "text", "text": text}, image_part(request.observation.rgb)])
        plan = self._ask(messages, lambda c: validate_plan(c, d), "plan")
        return PlanResponse(plan=plan, backend=self.name, model=self.settings.openai_model)

    def reflect(self, request: ReflectRequest) -> ReflectResponse:
        d = request.observation.description
        if request.failed_step >= len(request.plan.steps):
            raise PlannerError(
                ErrorCode.invalid_request,
                f"failed_step {request.failed_step} is past the plan's last step ({len(request.plan.steps) - 1})",
            )
        text = prompts.render(
            "reflect.md",
            instruction=request.instruction,
            plan_text=" -> ".join(s.label() for s in request.plan.steps),
            failed_step=request.failed_step,
            failed_label=request.plan.steps[request.failed_step].label(),
            error_code=request.error.code.value,
            error_message=request.error.message,
            scene_text=d.text,
            aperture_m=f"{d.gripper_max_aperture_m:.3f}",
            history=history_text(request.history),
        )
        messages = self._messages([{"type": "text", "text": text}, image_part(request.observation.rgb)])
        reflection = self._ask(messages, validate_reflection, "reflection")
        return ReflectResponse(reflection=reflection, backend=self.name)

    def select(self, request: SelectRequest) -> SelectResponse:
        check_candidates(request.candidates)
        d = request.description
        numbers = [c.index for c in request.candidates]
        lines = []
        for c in request.candidates:
            lines.append(
                f"- Candidate {c.index}: object at {_fmt(c.pose.position)} m, heading "
                f"{math.degrees(yaw_of(c.pose.orientation)):.0f} deg{'' if c.image else ' (no image)'}"
            )
        text = prompts.render(
            "select.md",
            instruction=request.instruction,
            step_label=request.step.label(),
            next_step_label=_label(request.next_step),
            scene_text=d.text,
            target_text=target_text(d),
            candidates_text="\n".join(lines),
            candidate_numbers=", ".join(str(n) for n in numbers),
        )
        content: list[dict[str, Any]] = [{"type": "text", "text": text}]
        for c in request.candidates:
            if c.image is not None:
                content += [{"type": "text", "text": f"Candidate {c.index}:"}, image_part(c.image)]
        index, reasoning = self._ask(self._messages(content), lambda a: validate_selection(a, numbers), "selection")
        return SelectResponse(index=index, reasoning=reasoning, backend=self.name)

    def ground(self, request: GroundRequest) -> GroundResponse:
        """Ask the grounding model (setting ``grounding_model``) for the region and a pixel on it.

        The pixel is validated inside the image sent (one retry on a bad answer) and scaled to the
        camera's intrinsics when the image was sent at another size.
        """
        place = check_place(request)
        obs = request.observation
        d = obs.description
        width, height = obs.rgb.width, obs.rgb.height
        meaning = GENERIC_PLACES.get(place) or f"the foot of the fixture '{place}' on the side facing the object"
        text = prompts.render(
            "ground.md",
            instruction=request.instruction,
            step_label=request.step.label(),
            scene_text=d.text,
            place=place,
            place_meaning=meaning,
            width=width,
            height=height,
            u_max=width - 1,
            v_max=height - 1,
        )
        messages = [{"role": "user", "content": [{"type": "text", "text": text}, image_part(obs.rgb)]}]
        model = self.settings.grounding_model or self.settings.openai_model
        k = obs.camera.intrinsics

        def validate(content: str) -> tuple[str, tuple[float, float], str]:
            region, (u, v), reasoning = validate_grounding(content, width, height)
            if (k.width, k.height) != (width, height):  # the image was sent at another size: camera pixels
                u = min(max(u * k.width / width, 0.0), k.width - 1.0)
                v = min(max(v * k.height / height, 0.0), k.height - 1.0)
            ground_on_table(u, v, obs.camera, d)
            return region, (u, v), reasoning

        region, (u, v), reasoning = self._ask(messages, validate, "grounding", model=model)
        return GroundResponse(
            place=str(request.step.params["place"]),
            region=region,
            pixel=(u, v),
            anchor=None,
            reasoning=reasoning,
            backend=self.name,
            model=model,
        )

    # ------------------------------------------------------------------ plumbing

    def _messages(self, user_content: list[dict[str, Any]]) -> list[dict[str, Any]]:
        return [
            {"role": "system", "content": prompts.render("system.md")},
            {"role": "user", "content": user_content},
        ]

    def _ask(
        self, messages: list[dict[str, Any]], validate: Callable[[str], T], what: str, *, model: str | None = None
    ) -> T:
        """Complete, validate, and on an invalid answer ask once more with the problem spelled out.

        ``model`` overrides ``openai_model`` (grounding uses ``grounding_model``).
        """
        model = model or self.settings.openai_model
        budget = self.settings.budget_s
        deadline = self._clock() + budget
        try:
            return self._ask_within(messages, validate, what, model, deadline)
        except BudgetExceededError as exc:
            raise PlannerError(
                ErrorCode.service_unavailable,
                f"the {what} task ran out of its {budget:g} s time budget (PLANNER_BUDGET_S): {exc}. "
                "The VLM endpoint is too slow or keeps failing; retry later or raise the budget.",
            ) from None

    def _ask_within(
        self, messages: list[dict[str, Any]], validate: Callable[[str], T], what: str, model: str, deadline: float
    ) -> T:
        content = self._complete(messages, model=model, deadline=deadline)
        try:
            return validate(content)
        except InvalidAnswerError as exc:
            first = str(exc)
            log.warning("invalid %s from %s, asking again: %s", what, model, first)
            retry = [
                *messages,
                {"role": "assistant", "content": content},
                {
                    "role": "user",
                    "content": f"Your answer was invalid: {first} "
                    "Answer again with only the JSON object described above, fixing that problem.",
                },
            ]
        content = self._complete(retry, model=model, deadline=deadline)
        try:
            return validate(content)
        except InvalidAnswerError as second:
            raise PlannerError(
                ErrorCode.planner_error,
                f"model {model!r} gave an invalid {what} twice; "
                f"first: {first}; then: {second}. Try a stronger model or check the prompts.",
            ) from None

    def _backoff(self, attempt: int, retry_after: str | None) -> float:
        if retry_after is not None:
            try:
                return min(RETRY_AFTER_CAP_S, max(0.0, float(retry_after)))
            except ValueError:
                pass
        delay = min(BACKOFF_CAP_S, BACKOFF_BASE_S * 2**attempt)
        return delay * (0.5 + 0.5 * self._rng.random())

    def _complete(
        self, messages: list[dict[str, Any]], *, model: str | None = None, deadline: float | None = None
    ) -> str:
        """One chat completion's message content, with bounded retries on 429, 5xx and transport errors.

        ``deadline`` (on the backend's clock): no request starts after it, each request's timeout is cut to the
        time left, and a backoff sleep that would end past it is not slept (:class:`BudgetExceededError`).
        """
        s = self.settings
        started = self._clock()
        model = model or s.openai_model
        body = {
            "model": model,
            "messages": messages,
            "response_format": {"type": "json_object"},
            "temperature": s.temperature,
        }
        headers = {"Content-Type": "application/json"}
        if s.openai_api_key is not None and s.openai_api_key.get_secret_value():
            headers["Authorization"] = f"Bearer {s.openai_api_key.get_secret_value()}"
        attempts = s.max_retries + 1
        last = ""
        for attempt in range(attempts):
            retry_after = None
            timeout = None
            if deadline is not None:
                left = deadline - self._clock()
                if left <= 0:
                    raise BudgetExceededError(
                        f"{attempt} request(s) in {self._clock() - started:.1f} s" + (f"; last: {last}" if last else "")
                    )
                if left < s.timeout_s:
                    timeout = httpx.Timeout(left, connect=min(10.0, left))
            try:
                if timeout is None:
                    response = self._client.post(self._url, json=body, headers=headers)
                else:
                    response = self._client.post(self._url, json=body, headers=headers, timeout=timeout)
            except httpx.TimeoutException as exc:
                last = f"timed out after {s.timeout_s:g} s ({type(exc).__name__})"
            except httpx.TransportError as exc:
                last = f"could not connect ({type(exc).__name__}: {exc})"
            else:
                if response.status_code == 429 or response.status_code >= 500:
                    last = f"HTTP {response.status_code}: {_quote(response.text)}"
                    retry_after = response.headers.get("retry-after")
                elif response.status_code >= 400:
                    hint = " Check PLANNER_OPENAI_API_KEY." if response.status_code in (401, 403) else ""
                    raise PlannerError(
                        ErrorCode.planner_error,
                        f"VLM endpoint {self._url} refused the request with HTTP {response.status_code}: "
                        f"{_quote(response.text)}.{hint} Check the model name {model!r} and the base URL.",
                    )
                else:
                    return self._content(response)
            if attempt + 1 < attempts:
                delay = self._backoff(attempt, retry_after)
                if deadline is not None and self._clock() + delay >= deadline:
                    raise BudgetExceededError(
                        f"{attempt + 1} request(s) in {self._clock() - started:.1f} s, and the next retry's "
                        f"{delay:.2f} s backoff would end past it; last: {last}"
                    )
                log.warning(
                    "VLM endpoint %s: %s; retry %d/%d in %.2f s", self._url, last, attempt + 1, s.max_retries, delay
                )
                VLM_RETRIES.labels(self.name).inc()
                self._sleep(delay)
        raise PlannerError(
            ErrorCode.service_unavailable,
            f"VLM endpoint {self._url} failed {attempts} time(s); last: {last}. "
            "Check that the server is up and PLANNER_OPENAI_BASE_URL is right, or retry later.",
        )

    def _content(self, response: httpx.Response) -> str:
        try:
            data = response.json()
        except ValueError:
            raise PlannerError(
                ErrorCode.planner_error,
                f"VLM endpoint {self._url} answered HTTP {response.status_code} with a body that is not JSON: "
                f"{_quote(response.text)}; is PLANNER_OPENAI_BASE_URL an OpenAI-compatible API?",
            ) from None
        try:
            content = data["choices"][0]["message"]["content"]
        except (KeyError, IndexError, TypeError):
            raise PlannerError(
                ErrorCode.planner_error,
                f"VLM endpoint {self._url} answered without choices[0].message.content: {_quote(response.text)}",
            ) from None
        usage = data.get("usage") if isinstance(data, dict) else None
        if isinstance(usage, dict):
            for kind in ("prompt", "completion"):
                count = usage.get(f"{kind}_tokens")
                if isinstance(count, int) and count >= 0:
                    VLM_TOKENS.labels(self.name, kind).inc(count)
        if not isinstance(content, str):
            return "" if content is None else json.dumps(content)
        return content
