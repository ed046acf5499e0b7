"""A VLM backend over any OpenAI-compatible chat-completions endpoint (OpenAI, vLLM, Ollama, LM Studio, ...).

Every call is one ``POST {base_url}/chat/completions`` with a system prompt (the primitives, in a
PDDL-like style) and a user message of text plus images as ``data:image/png;base64`` URLs, asking for
a JSON object: by default with ``response_format`` ``json_schema`` (a named schema per call kind:
``plan``, ``reflection``, ``selection``, ``grounding``; :mod:`~services.planner.backends.schemas`),
else JSON mode or plain text (setting ``openai_response_format``). A server that answers HTTP 400 naming
``response_format`` gets the next weaker format at once, remembered for the backend's life.

Failures are classed by what they mean (``adaptpnp.errors``):

- configuration (``configuration_error``, infrastructure: the demo exits 2, bench does not count it): 401/403
  (the key, ``PLANNER_OPENAI_API_KEY``), a model the server does not have (``PLANNER_OPENAI_MODEL`` or
  ``PLANNER_GROUNDING_MODEL``), a URL that is not a chat-completions API (``PLANNER_OPENAI_BASE_URL``).
- transport (``service_unavailable``, infrastructure): a 429, a 5xx, a connection error or an answer without
  choices is retried up to ``max_retries`` times with exponential backoff and jitter (seeded, sleep
  injectable), honouring a numeric ``Retry-After``; a read timeout is not retried (a hanging server hangs
  again), so it costs one ``timeout_s``. Upstream error bodies are summarised (the error's message, cut, with
  anything like a key masked), never quoted whole.
- time: each planner task (one plan, reflection, selection or grounding answer) has a total budget ``budget_s``
  over all its HTTP attempts, backoff sleeps and the re-ask; each request's timeout is cut to what is left and a
  backoff that would overrun it is not slept; the message names the cut that happened (the per-request timeout
  or the budget). Clock injectable.
- content (``invalid_answer``, reflectable: the loop spends a replan and the reflector hears what was wrong): the
  answer is parsed tolerantly and validated strictly (:mod:`~services.planner.backends.answers`); a truncated
  answer (``finish_reason: length``) and a refusal get their own messages. An invalid answer is re-asked once
  with the problem appended; a second invalid answer raises ``PlannerError(invalid_answer)`` saying both.

Token use (prompt, completion) and the images sent are counted per planner task and returned in each
response's ``usage``.
"""

from __future__ import annotations

import json
import logging
import random
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

import httpx

from adaptpnp.contracts import (
    ErrorCode,
    PlanRequest,
    PlanResponse,
    ReflectRequest,
    ReflectResponse,
    SelectRequest,
    SelectResponse,
)
from adaptpnp.contracts.grounding import GroundRequest, GroundResponse
from adaptpnp.contracts.observation import ViewName, view_of, views_of
from services.common.metrics import VLM_RETRIES, VLM_TOKENS
from services.planner import prompts
from services.planner.backends import schemas
from services.planner.backends.answers import (
    KNOWN_PARAMS,
    WORKSPACE_MARGIN_M,
    InvalidAnswerError,
    ground_on_table,
    grounding_view,
    parse_json_object,
    validate_grounding,
    validate_plan,
    validate_reflection,
    validate_selection,
)
from services.planner.backends.prompting import (
    camera_facts,
    candidates_text,
    data_json,
    fence_instruction,
    history_text,
    image_part,
    next_step_label,
    observation_parts,
    target_text,
    views_text,
)
from services.planner.base import (
    GENERIC_PLACES,
    PlannerError,
    check_candidates,
    check_place,
    known_places,
    movable_object_names,
)
from services.planner.settings import PlannerSettings

log = logging.getLogger("adaptpnp.planner.openai")

T = TypeVar("T")

__all__ = [
    "KNOWN_PARAMS",
    "WORKSPACE_MARGIN_M",
    "InvalidAnswerError",
    "OpenAIBackend",
    "ground_on_table",
    "parse_json_object",
    "validate_grounding",
    "validate_plan",
    "validate_reflection",
    "validate_selection",
]

#: First backoff delay, seconds; doubles with every retry up to BACKOFF_CAP_S.
BACKOFF_BASE_S = 0.5
BACKOFF_CAP_S = 8.0
#: Longest Retry-After we honour, seconds.
RETRY_AFTER_CAP_S = 30.0
#: Longest summary of an upstream error body, characters.
SUMMARY_CHARS = 160
#: Looks like a credential (OpenAI-style keys, bearer tokens): masked in any summary.
_SECRET = re.compile(r"(sk-[A-Za-z0-9_*\-]{4,}|Bearer\s+\S+|[A-Za-z0-9_\-]{32,})")


class BudgetExceededError(Exception):
    """A planner task ran out of its time budget (raised inside the backend, reported as a PlannerError)."""


@dataclass
class Usage:
    """What one planner task sent and spent: requests, tokens the server reported, images sent."""

    requests: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    images: int = 0

    def as_dict(self) -> dict[str, int]:
        return {
            "requests": self.requests,
            "prompt_tokens": self.prompt_tokens,
            "completion_tokens": self.completion_tokens,
            "images": self.images,
        }


@dataclass
class Completion:
    """One chat completion's first choice: its text, why it stopped, and a refusal if the model refused."""

    content: str
    finish_reason: str | None = None
    refusal: str | None = None
    usage: dict[str, Any] = field(default_factory=dict)


def _count_images(messages: list[dict[str, Any]]) -> int:
    return sum(
        1
        for m in messages
        if isinstance(m.get("content"), list)
        for p in m["content"]
        if isinstance(p, dict) and p.get("type") == "image_url"
    )


class OpenAIBackend:
    """Planner, reflector, selector and grounder backed by an OpenAI-compatible multimodal chat model."""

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
        self._format: schemas.ResponseFormat = settings.openai_response_format
        self._secrets = [settings.openai_api_key.get_secret_value()] if settings.openai_api_key else []

    def close(self) -> None:
        """Close the HTTP connection pool."""
        self._client.close()

    # ------------------------------------------------------------------ requests

    def plan(self, request: PlanRequest) -> PlanResponse:
        d = request.observation.description
        objects = movable_object_names(d)
        text = prompts.render(
            "plan.md",
            instruction=fence_instruction(request.instruction),
            scene_text=d.text,
            object_names=", ".join(objects),
            place_words=", ".join(f'"{p}"' for p in known_places(d)),
            target_object=d.target_object,
            target_text=target_text(d),
            aperture_m=f"{d.gripper_max_aperture_m:.3f}",
            history=history_text(request.history),
            data_json=data_json(scene=d, history=request.history),
        )
        messages = self._messages([{"type": "text", "text": text}, *observation_parts(request.observation)])
        schema = schemas.plan_schema(objects, known_places(d))
        plan, usage = self._ask(messages, lambda c: validate_plan(c, d), "plan", schema)
        return PlanResponse(plan=plan, backend=self.name, model=self.settings.openai_model, usage=usage.as_dict())

    def reflect(self, request: ReflectRequest) -> ReflectResponse:
        d = request.observation.description
        if request.failed_step >= len(request.plan.steps):
            raise PlannerError(
                ErrorCode.invalid_request,
                f"failed_step {request.failed_step} is past the plan's last step ({len(request.plan.steps) - 1})",
            )
        text = prompts.render(
            "reflect.md",
            instruction=fence_instruction(request.instruction),
            plan_text=" -> ".join(s.label() for s in request.plan.steps),
            failed_step=request.failed_step,
            failed_label=request.plan.steps[request.failed_step].label(),
            error_code=request.error.code.value,
            error_message=request.error.message,
            scene_text=d.text,
            aperture_m=f"{d.gripper_max_aperture_m:.3f}",
            history=history_text(request.history),
            data_json=data_json(
                scene=d,
                plan=request.plan,
                failed_step=request.failed_step,
                error=request.error,
                history=request.history,
            ),
        )
        messages = self._messages([{"type": "text", "text": text}, *observation_parts(request.observation)])
        reflection, usage = self._ask(messages, validate_reflection, "reflection", schemas.reflection_schema())
        return ReflectResponse(reflection=reflection, backend=self.name, usage=usage.as_dict())

    def select(self, request: SelectRequest) -> SelectResponse:
        check_candidates(request.candidates)
        d = request.description
        numbers = [c.index for c in request.candidates]
        text = prompts.render(
            "select.md",
            instruction=fence_instruction(request.instruction),
            step_label=request.step.label(),
            next_step_label=next_step_label(request.next_step),
            scene_text=d.text,
            target_text=target_text(d),
            candidates_text=candidates_text(request.candidates),
            candidate_numbers=", ".join(str(n) for n in numbers),
            data_json=data_json(
                scene=d,
                step=request.step,
                next_step=request.next_step,
                candidates=[
                    {"index": c.index, "pose": c.pose.model_dump(mode="json"), "scores": c.scores}
                    for c in request.candidates
                ],
            ),
        )
        content: list[dict[str, Any]] = [{"type": "text", "text": text}]
        for c in request.candidates:
            if c.image is not None:
                content += [{"type": "text", "text": f"Candidate {c.index}:"}, image_part(c.image)]
        (index, reasoning), usage = self._ask(
            self._messages(content),
            lambda a: validate_selection(a, numbers),
            "selection",
            schemas.selection_schema(numbers),
        )
        return SelectResponse(index=index, reasoning=reasoning, backend=self.name, usage=usage.as_dict())

    def ground(self, request: GroundRequest) -> GroundResponse:
        """Ask the grounding model (setting ``grounding_model``) for the region and a pixel on it.

        The pixel is validated inside the image sent (one retry on a bad answer) and scaled to the
        camera's intrinsics when the image was sent at another size.
        """
        place = check_place(request)
        obs = request.observation
        d = obs.description
        views = views_of(obs)
        sent = {name: (view_of(obs, name).rgb.width, view_of(obs, name).rgb.height) for name in views}
        width, height = sent["scene"]
        meaning = GENERIC_PLACES.get(place) or f"the foot of the fixture '{place}' on the side facing the object"
        text = prompts.render(
            "ground.md",
            instruction=fence_instruction(request.instruction),
            step_label=request.step.label(),
            scene_text=d.text,
            place=place,
            place_meaning=meaning,
            views_text=views_text(sent),
            width=width,
            height=height,
            u_max=width - 1,
            v_max=height - 1,
            data_json=data_json(scene=d, step=request.step, cameras=camera_facts(obs)),
        )
        messages = [{"role": "user", "content": [{"type": "text", "text": text}, *observation_parts(obs)]}]
        model = self.settings.grounding_model or self.settings.openai_model

        def validate(content: str) -> tuple[str, ViewName, tuple[float, float], str]:
            view = grounding_view(content, views)
            w, h = sent[view]
            region, (u, v), reasoning = validate_grounding(content, w, h)
            cam = view_of(obs, view).camera
            k = cam.intrinsics
            if (k.width, k.height) != (w, h):  # the image was sent at another size: camera pixels
                u = min(max(u * k.width / w, 0.0), k.width - 1.0)
                v = min(max(v * k.height / h, 0.0), k.height - 1.0)
            ground_on_table(u, v, cam, d)
            return region, view, (u, v), reasoning  # type: ignore[return-value]

        (region, view, (u, v), reasoning), usage = self._ask(
            messages, validate, "grounding", schemas.grounding_schema(views), model=model
        )
        return GroundResponse(
            place=str(request.step.params["place"]),
            region=region,
            pixel=(u, v),
            view=view,
            anchor=None,
            reasoning=reasoning,
            backend=self.name,
            model=model,
            usage=usage.as_dict(),
        )

    # ------------------------------------------------------------------ plumbing

    def _messages(self, user_content: list[dict[str, Any]]) -> list[dict[str, Any]]:
        return [
            {"role": "system", "content": prompts.render("system.md")},
            {"role": "user", "content": user_content},
        ]

    def _ask(
        self,
        messages: list[dict[str, Any]],
        validate: Callable[[str], T],
        what: str,
        schema: dict[str, Any],
        *,
        model: str | None = None,
    ) -> tuple[T, Usage]:
        """Complete, validate, and on an invalid answer ask once more with the problem spelled out.

        ``model`` overrides ``openai_model`` (grounding uses ``grounding_model``); ``schema`` is the answer's JSON
        schema, sent when the response format is ``json_schema``. Returns the answer and the task's usage.
        """
        model = model or self.settings.openai_model
        budget = self.settings.budget_s
        deadline = self._clock() + budget
        usage = Usage()
        try:
            return self._ask_within(messages, validate, what, model, schema, deadline, usage), usage
        except BudgetExceededError as exc:
            raise PlannerError(
                ErrorCode.service_unavailable,
                f"the {what} task ran out of its {budget:g} s time budget (PLANNER_BUDGET_S): {exc}. "
                "The VLM endpoint is too slow or keeps failing; retry later or raise the budget.",
            ) from None

    def _ask_within(
        self,
        messages: list[dict[str, Any]],
        validate: Callable[[str], T],
        what: str,
        model: str,
        schema: dict[str, Any],
        deadline: float,
        usage: Usage,
    ) -> T:
        answer = self._complete(messages, model=model, deadline=deadline, what=what, schema=schema, usage=usage)
        try:
            return validate(self._checked(answer))
        except InvalidAnswerError as exc:
            first = str(exc)
            log.warning("invalid %s from %s, asking again: %s", what, model, first)
            retry = [
                *messages,
                {"role": "assistant", "content": answer.content},
                {
                    "role": "user",
                    "content": f"Your answer was invalid: {first} "
                    "Answer again with only the JSON object described above, fixing that problem.",
                },
            ]
        answer = self._complete(retry, model=model, deadline=deadline, what=what, schema=schema, usage=usage)
        try:
            return validate(self._checked(answer))
        except InvalidAnswerError as second:
            raise PlannerError(
                ErrorCode.invalid_answer,
                f"model {model!r} gave an invalid {what} twice; first: {first}; then: {second}. "
                "The episode loop replans; if this repeats, try a stronger model or check the prompts.",
            ) from None

    def _checked(self, answer: Completion) -> str:
        """The answer's text; ``InvalidAnswerError`` for a refusal or an answer cut at the token limit."""
        if answer.refusal:
            raise InvalidAnswerError(f"the model refused to answer: {self._summarise_text(answer.refusal)}")
        if answer.finish_reason == "length":
            limit = self.settings.max_tokens
            raise InvalidAnswerError(
                "the answer was cut off at the token limit (finish_reason 'length'"
                + (f", PLANNER_MAX_TOKENS={limit}" if limit else "")
                + "): keep the reasoning shorter and give the complete JSON object"
            )
        if answer.finish_reason == "content_filter":
            raise InvalidAnswerError("the server's content filter stopped the answer (finish_reason 'content_filter')")
        if not answer.content.strip():
            raise InvalidAnswerError("the answer was empty: give the JSON object described above")
        return answer.content

    def _backoff(self, attempt: int, retry_after: str | None) -> float:
        if retry_after is not None:
            try:
                return min(RETRY_AFTER_CAP_S, max(0.0, float(retry_after)))
            except ValueError:
                pass
        delay = min(BACKOFF_CAP_S, BACKOFF_BASE_S * 2**attempt)
        return delay * (0.5 + 0.5 * self._rng.random())

    def _body(self, messages: list[dict[str, Any]], model: str, what: str, schema: dict[str, Any]) -> dict[str, Any]:
        s = self.settings
        body: dict[str, Any] = {"model": model, "messages": messages, "temperature": s.temperature}
        fmt = schemas.response_format(self._format, what, schema, strict=s.openai_strict_schema)
        if fmt is not None:
            body["response_format"] = fmt
        if s.max_tokens:
            body["max_tokens"] = s.max_tokens
        return body

    def _complete(
        self,
        messages: list[dict[str, Any]],
        *,
        model: str | None = None,
        deadline: float | None = None,
        what: str = "answer",
        schema: dict[str, Any] | None = None,
        usage: Usage | None = None,
    ) -> Completion:
        """One chat completion's first choice, with bounded retries on 429, 5xx, connection errors, no choices.

        ``deadline`` (on the backend's clock): no request starts after it, each request's timeout is cut to the
        time left, and a backoff sleep that would end past it is not slept (:class:`BudgetExceededError`).
        """
        s = self.settings
        started = self._clock()
        model = model or s.openai_model
        usage = usage if usage is not None else Usage()
        headers = {"Content-Type": "application/json"}
        if self._secrets and self._secrets[0]:
            headers["Authorization"] = f"Bearer {self._secrets[0]}"
        attempts = s.max_retries + 1
        last = ""
        attempt = 0
        while attempt < attempts:
            body = self._body(messages, model, what, schema or {})
            retry_after = None
            timeout_s, cut = s.timeout_s, False
            if deadline is not None:
                left = deadline - self._clock()
                if left <= 0:
                    raise BudgetExceededError(
                        f"{attempt} request(s) in {self._clock() - started:.1f} s" + (f"; last: {last}" if last else "")
                    )
                if left < s.timeout_s:
                    timeout_s, cut = left, True
            usage.requests += 1
            usage.images += _count_images(messages)
            try:
                response = self._client.post(
                    self._url,
                    json=body,
                    headers=headers,
                    timeout=httpx.Timeout(timeout_s, connect=min(10.0, timeout_s)),
                )
            except httpx.TimeoutException as exc:
                if isinstance(exc, httpx.ConnectTimeout | httpx.PoolTimeout):
                    last = f"could not connect within {min(10.0, timeout_s):.1f} s ({type(exc).__name__})"
                elif cut:
                    raise BudgetExceededError(
                        f"request {attempt + 1} timed out after {timeout_s:.1f} s, the time left of the budget"
                    ) from None
                else:
                    raise PlannerError(
                        ErrorCode.service_unavailable,
                        f"VLM endpoint {self._url} did not answer the {what} within the per-request timeout of "
                        f"{s.timeout_s:g} s (PLANNER_TIMEOUT_S); a hanging server is not asked again. Check the "
                        "server's load, or raise PLANNER_TIMEOUT_S for a slow model.",
                    ) from None
            except httpx.TransportError as exc:
                last = f"could not connect ({type(exc).__name__}: {self._summarise_text(str(exc))})"
            else:
                status = response.status_code
                if status == 429 or status >= 500:
                    last = f"HTTP {status}: {self._summarise(response)}"
                    retry_after = response.headers.get("retry-after")
                elif status >= 400:
                    if self._downgrade_format(response):
                        continue  # the same attempt again, in the next weaker response format
                    raise self._refused(response, model)
                else:
                    completion = self._completion(response)
                    if completion is not None:
                        self._count(usage, completion.usage)
                        return completion
                    last = "HTTP 200 without any choice (empty 'choices')"
            attempt += 1
            if attempt < attempts:
                delay = self._backoff(attempt - 1, retry_after)
                if deadline is not None and self._clock() + delay >= deadline:
                    raise BudgetExceededError(
                        f"{attempt} request(s) in {self._clock() - started:.1f} s, and the next retry's "
                        f"{delay:.2f} s backoff would end past it; last: {last}"
                    )
                log.warning(
                    "VLM endpoint %s: %s; retry %d/%d in %.2f s", self._url, last, attempt, s.max_retries, delay
                )
                VLM_RETRIES.labels(self.name).inc()
                self._sleep(delay)
        raise PlannerError(
            ErrorCode.service_unavailable,
            f"VLM endpoint {self._url} failed {attempts} time(s); last: {last}. "
            "Check that the server is up and PLANNER_OPENAI_BASE_URL is right, or retry later.",
        )

    def _count(self, usage: Usage, reported: dict[str, Any]) -> None:
        for kind in ("prompt", "completion"):
            count = reported.get(f"{kind}_tokens")
            if isinstance(count, int) and not isinstance(count, bool) and count >= 0:
                setattr(usage, f"{kind}_tokens", getattr(usage, f"{kind}_tokens") + count)
                VLM_TOKENS.labels(self.name, kind).inc(count)

    # ------------------------------------------------------------------ answers and upstream errors

    def _downgrade_format(self, response: httpx.Response) -> bool:
        """After a 400 naming ``response_format``: switch to the next weaker format (True), if any is left."""
        if response.status_code not in (400, 422):
            return False
        text = response.text.lower()
        if "response_format" not in text and "json_schema" not in text and "json_object" not in text:
            return False
        weaker = schemas.FALLBACK.get(self._format)
        if weaker is None:
            return False
        log.warning(
            "VLM endpoint %s rejected response_format %r (%s); using %r from now on",
            self._url,
            self._format,
            self._summarise(response),
            weaker,
        )
        self._format = weaker
        return True

    def _refused(self, response: httpx.Response, model: str) -> PlannerError:
        """The error for a 4xx other than 429: configuration (key, model, URL) or a request the server rejects."""
        status = response.status_code
        summary = self._summarise(response)
        model_setting = (
            "PLANNER_GROUNDING_MODEL"
            if model == self.settings.grounding_model and model != self.settings.openai_model
            else "PLANNER_OPENAI_MODEL"
        )
        lowered = summary.lower()
        if status in (401, 403):
            return PlannerError(
                ErrorCode.configuration_error,
                f"VLM endpoint {self._url} refused the credentials with HTTP {status} ({summary}). Set "
                "PLANNER_OPENAI_API_KEY (or OPENAI_API_KEY) to a valid key for this server, or leave it unset for a "
                "local server that needs none.",
            )
        model_missing = "model" in lowered and any(
            w in lowered for w in ("not found", "does not exist", "not exist", "unknown", "no such", "invalid model")
        )
        if model_missing:
            return PlannerError(
                ErrorCode.configuration_error,
                f"VLM endpoint {self._url} has no model {model!r} (HTTP {status}: {summary}). Set {model_setting} to "
                "a model the server serves (its GET /models lists them; for Ollama, `ollama pull` it first).",
            )
        if status in (404, 405):
            return PlannerError(
                ErrorCode.configuration_error,
                f"{self._url} is not an OpenAI-compatible chat-completions API (HTTP {status}: {summary}). Set "
                "PLANNER_OPENAI_BASE_URL to the API's base URL, usually ending in /v1 (requests go to "
                "'{base_url}/chat/completions').",
            )
        return PlannerError(
            ErrorCode.planner_error,
            f"VLM endpoint {self._url} rejected the request with HTTP {status} ({summary}); check that model "
            f"{model!r} ({model_setting}) takes images, and the server's limits on request and image size.",
        )

    def _summarise_text(self, text: str) -> str:
        for secret in self._secrets:
            if secret:
                text = text.replace(secret, "***")
        text = _SECRET.sub("***", " ".join(text.split()))
        return text if len(text) <= SUMMARY_CHARS else text[:SUMMARY_CHARS] + "..."

    def _summarise(self, response: httpx.Response) -> str:
        """An upstream error body in a few words: the error's message and code, masked and cut, never the body."""
        try:
            data = response.json()
        except ValueError:
            return f"a {len(response.content)}-byte body that is not JSON"
        err = data.get("error", data) if isinstance(data, dict) else data
        if isinstance(err, dict):
            message = err.get("message") or err.get("detail") or ""
            code = err.get("code") or err.get("type") or ""
            text = f"{message}" + (f" [{code}]" if code else "")
        elif isinstance(err, str):
            text = err
        else:
            text = ""
        return self._summarise_text(str(text)) or "no error message"

    def _completion(self, response: httpx.Response) -> Completion | None:
        """The first choice of a 200 answer; None when it has no choices (retried like a transient failure)."""
        try:
            data = response.json()
        except ValueError:
            raise PlannerError(
                ErrorCode.configuration_error,
                f"VLM endpoint {self._url} answered HTTP {response.status_code} with "
                f"{self._summarise(response)}; is PLANNER_OPENAI_BASE_URL an OpenAI-compatible API?",
            ) from None
        if not isinstance(data, dict):
            raise PlannerError(
                ErrorCode.configuration_error,
                f"VLM endpoint {self._url} answered with a JSON {type(data).__name__}, not a chat completion; is "
                "PLANNER_OPENAI_BASE_URL an OpenAI-compatible API?",
            )
        choices = data.get("choices")
        if not choices:
            return None
        choice = choices[0] if isinstance(choices, list) and isinstance(choices[0], dict) else {}
        message = choice.get("message") if isinstance(choice.get("message"), dict) else {}
        content = message.get("content")
        if isinstance(content, list):  # content parts: keep the text ones
            content = "".join(p.get("text", "") for p in content if isinstance(p, dict))
        elif content is not None and not isinstance(content, str):
            content = json.dumps(content)
        refusal = message.get("refusal")
        usage = data.get("usage") if isinstance(data.get("usage"), dict) else {}
        return Completion(
            content=content or "",
            finish_reason=choice.get("finish_reason"),
            refusal=refusal if isinstance(refusal, str) and refusal.strip() else None,
            usage=usage,
        )
