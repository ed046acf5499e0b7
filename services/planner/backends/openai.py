"""A VLM backend over any OpenAI-compatible chat-completions endpoint (OpenAI, vLLM, Ollama, ...).

Every call is one ``POST {base_url}/chat/completions`` with a system prompt (the primitives, in a
PDDL-like style) and a user message of text plus images as ``data:image/png;base64`` URLs, asking
for a JSON object (``response_format={"type": "json_object"}``).

Failures are handled in two layers:

- transport: a 429, a 5xx, a timeout or a connection error is retried up to ``max_retries`` times
  with exponential backoff and jitter (seeded, sleep injectable), honouring a numeric
  ``Retry-After``; other 4xx answers fail at once. Exhausted retries raise
  ``PlannerError(service_unavailable)``.
- content: the answer is parsed as JSON and validated against the contract (a plan skeleton whose
  objects exist in the scene; a reflection; a candidate number that was offered; a pixel inside the
  image for grounding, asked of the separate ``grounding_model``). An invalid answer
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
from adaptpnp.geometry import yaw_of
from services.planner import prompts
from services.planner.backends.base import (
    GENERIC_PLACES,
    PlannerError,
    check_candidates,
    check_place,
    movable_object_names,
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
    return plan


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
    ) -> None:
        self.settings = settings
        self._sleep = sleep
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
        region, (u, v), reasoning = self._ask(
            messages, lambda c: validate_grounding(c, width, height), "grounding", model=model
        )
        k = obs.camera.intrinsics
        if (k.width, k.height) != (width, height):
            u = min(max(u * k.width / width, 0.0), k.width - 1.0)
            v = min(max(v * k.height / height, 0.0), k.height - 1.0)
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
        content = self._complete(messages, model=model)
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
        content = self._complete(retry, model=model)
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

    def _complete(self, messages: list[dict[str, Any]], *, model: str | None = None) -> str:
        """One chat completion's message content, with bounded retries on 429, 5xx and transport errors."""
        s = self.settings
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
            try:
                response = self._client.post(self._url, json=body, headers=headers)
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
                log.warning(
                    "VLM endpoint %s: %s; retry %d/%d in %.2f s", self._url, last, attempt + 1, s.max_retries, delay
                )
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
        if not isinstance(content, str):
            return "" if content is None else json.dumps(content)
        return content
