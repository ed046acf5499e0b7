"""Reading a VLM's answer: find the JSON object, accept the styles models write, check it as strictly as ever.

Models answer in many styles: bare JSON, JSON in a ```json fence, a sentence of prose (or a ``<think>``
section) around it, extra keys (``"confidence"``, ``"description"``), a capitalised primitive (``"Push"``),
``"plan": [...]`` for ``"steps"``, ``"index": "0"``. Everything here is tolerant about *form* and exactly as
strict as before about *content*: an unknown primitive, object, place word, tool, parameter or a pixel off the
image or off the workspace is an :class:`InvalidAnswerError` saying what was wrong (the backend re-asks once
with that text). Tolerance only ever maps a spelling onto one known value (a primitive, a movable object's name,
a place word); it never invents one.

The shapes the prompts document stay accepted unchanged: a plan's ``reasoning`` and ``steps`` of
``primitive``/``object``/``params``; a reflection's ``cause`` and ``advice``; a selection's ``index``; a
grounding's ``region`` and ``pixel``.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

from pydantic import ValidationError

from adaptpnp.camera import deproject
from adaptpnp.contracts import (
    InvalidPlanError,
    PlanSkeleton,
    Primitive,
    Reflection,
    SceneDescription,
    check_plan,
)
from adaptpnp.contracts.observation import camera_spec
from services.planner.base import known_places, movable_object_names, normalise_place

#: How much of a bad answer an error message quotes, characters.
QUOTE_CHARS = 300
#: The primitives a plan may use: the five the system prompt defines (not any raw stroke the executor also runs).
PLAN_PRIMITIVE_NAMES = ("push", "rotate", "grasp", "moveto", "release")
#: Plan step parameters the system understands (any other is rejected, so the model learns the schema).
KNOWN_PARAMS: dict[str, str] = {
    "place": "where the step takes the object (a place word)",
    "tool": "a movable object to push or pull with (push only)",
    "contact": "'alternate' to push or rotate from another face (push, rotate)",
    "approach": "'alternate' to grasp from another approach (grasp, or a push with a tool)",
}
#: The only value ``contact`` and ``approach`` take, and the primitives each applies to.
ALTERNATE = "alternate"
ALTERNATE_PARAMS: dict[str, tuple[Primitive, ...]] = {
    "contact": (Primitive.push, Primitive.rotate),
    "approach": (Primitive.grasp, Primitive.push),
}
#: A grounded point may lie this far outside the table's bounds (a fixture's top edge seen obliquely), metres.
WORKSPACE_MARGIN_M = 0.05

#: Longest plan reasoning kept, characters (the contract's limit; a longer chain of thought is cut, not refused).
REASONING_CHARS = 20000
#: Other names models give the plan's fields (keys are compared case-insensitively).
PLAN_KEYS = {"steps": ("steps", "plan", "actions", "plan_steps")}
STEP_KEYS = {
    "primitive": ("primitive", "action", "skill"),
    "object": ("object", "obj", "target_object", "object_name"),
    "params": ("params", "parameters", "args", "arguments"),
}
REFLECTION_KEYS = {
    "cause": ("cause", "root_cause", "reason", "failure_cause"),
    "advice": ("advice", "suggestion", "recommendation", "fix", "next_plan_advice"),
}
#: Spellings of the primitives besides their own names (after lower-casing and trimming).
PRIMITIVE_ALIASES = {"move_to": "moveto", "move to": "moveto", "move-to": "moveto", "move": "moveto"}
#: Strings a model writes for "no object" (a release).
NO_OBJECT = {"", "none", "null", "nil", "n/a", "-"}


class InvalidAnswerError(ValueError):
    """The model's answer does not fit the contract; the message says what was wrong."""


def quote(text: str) -> str:
    """A short, quoted excerpt of a model answer (never a whole long answer)."""
    return repr(text if len(text) <= QUOTE_CHARS else text[:QUOTE_CHARS] + "...")


def describe_validation(exc: ValidationError) -> str:
    """A pydantic error in a few words per problem: where, what, and what was given."""
    parts = []
    for err in exc.errors()[:5]:
        loc = ".".join(str(p) for p in err.get("loc", ())) or "answer"
        got = err.get("input")
        got_text = f" (got {json.dumps(got, default=str)[:120]})" if not isinstance(got, dict) else ""
        parts.append(f"{loc}: {err.get('msg')}{got_text}")
    return "; ".join(parts)


# ---------------------------------------------------------------------------------------------- finding JSON


def _objects_in(text: str) -> list[dict[str, Any]]:
    """Every top-level JSON object in ``text``, in order (scanning from each ``{`` not inside a found one)."""
    decoder = json.JSONDecoder()
    found: list[dict[str, Any]] = []
    i = text.find("{")
    while i != -1:
        try:
            value, end = decoder.raw_decode(text, i)
        except json.JSONDecodeError:
            i = text.find("{", i + 1)
            continue
        if isinstance(value, dict):
            found.append(value)
            i = text.find("{", end)
        else:
            i = text.find("{", i + 1)
    return found


def parse_json_object(content: str, expect: tuple[str, ...] = ()) -> dict[str, Any]:
    """The JSON object in a model answer: bare, in a ```json fence, or with prose around it.

    When the answer holds several objects (an example in the prose, then the answer), the last one with any of
    the ``expect`` keys (case-insensitive) wins, else the last one. A ``<think>...</think>`` section is skipped.
    """
    text = re.sub(r"<think>.*?</think>", "", content.strip(), flags=re.DOTALL | re.IGNORECASE).strip()
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        first_error = exc
    else:
        if isinstance(value, dict):
            return value
        if isinstance(value, list) and len(value) == 1 and isinstance(value[0], dict):
            return value[0]
        raise InvalidAnswerError(f"the answer must be a JSON object, got {type(value).__name__}: {quote(content)}")
    candidates: list[dict[str, Any]] = []
    for block in re.findall(r"```[a-zA-Z0-9_-]*\s*(.*?)```", text, flags=re.DOTALL):
        candidates += _objects_in(block)
    if not candidates:
        candidates = _objects_in(text)
    if not candidates:
        raise InvalidAnswerError(
            f"the answer is not valid JSON ({first_error.msg} at character {first_error.pos}) and holds no JSON "
            f"object: {quote(content)}"
        )
    wanted = {k.lower() for k in expect}
    matching = [c for c in candidates if wanted & {str(k).lower() for k in c}]
    return (matching or candidates)[-1]


def _lower_keys(data: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in data.items():
        out.setdefault(str(k).strip().lower(), v)
    return out


def _pick(data: dict[str, Any], names: tuple[str, ...]) -> tuple[bool, Any]:
    for name in names:
        if name in data:
            return True, data[name]
    return False, None


def _text(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value, default=str)


# ---------------------------------------------------------------------------------------------- plans


def _primitive(raw: Any) -> Any:
    if not isinstance(raw, str):
        return raw
    word = " ".join(raw.strip().lower().split())
    return PRIMITIVE_ALIASES.get(word, word)


def _object(raw: Any, objects: list[str]) -> Any:
    if raw is None:
        return None
    if not isinstance(raw, str):
        return raw
    word = raw.strip()
    if word.lower() in NO_OBJECT:
        return None
    by_lower = {o.lower(): o for o in objects}
    return by_lower.get(word.lower(), word)


def _step(raw: Any, objects: list[str]) -> Any:
    """One step in the documented shape; unknown keys dropped, known parameters given beside ``params`` moved in."""
    if not isinstance(raw, dict):
        return raw
    data = _lower_keys(raw)
    step: dict[str, Any] = {}
    has, value = _pick(data, STEP_KEYS["primitive"])
    if has:
        step["primitive"] = _primitive(value)
    has, value = _pick(data, STEP_KEYS["object"])
    step["object"] = _object(value, objects) if has else None
    has, params = _pick(data, STEP_KEYS["params"])
    params = dict(params) if isinstance(params, dict) else ({} if params in (None, [], "") else params)
    if isinstance(params, dict):
        params = {str(k).strip().lower(): v for k, v in params.items()}
        for name in KNOWN_PARAMS:  # "place" written beside "params" instead of inside it
            if name in data and name not in params and data[name] is not None:
                params[name] = data[name]
        params = {k: v for k, v in params.items() if v is not None}  # an optional parameter given as null: absent
    step["params"] = params
    return step


def validate_plan(content: str, description: SceneDescription) -> PlanSkeleton:
    """A plan skeleton from a model answer, checked against the scene's movable objects, places and tools."""
    data = _lower_keys(parse_json_object(content, expect=("steps", "plan", "actions")))
    objects = movable_object_names(description)
    if isinstance(data.get("plan"), dict) and "steps" not in data:  # {"plan": {"steps": [...]}, "reasoning": ...}
        inner = _lower_keys(data["plan"])
        data = {**inner, **({"reasoning": data["reasoning"]} if "reasoning" in data else {})}
    has, steps = _pick(data, PLAN_KEYS["steps"])
    reasoning = data.get("reasoning", data.get("thought", data.get("thoughts", "")))
    shaped: dict[str, Any] = {"reasoning": "" if reasoning is None else _text(reasoning)[:REASONING_CHARS]}
    if has:
        shaped["steps"] = [_step(s, objects) for s in steps] if isinstance(steps, list) else steps
        for i, step in enumerate(shaped["steps"] if isinstance(shaped["steps"], list) else []):
            primitive = step.get("primitive") if isinstance(step, dict) else None
            if isinstance(primitive, str) and primitive not in PLAN_PRIMITIVE_NAMES:
                raise InvalidAnswerError(
                    f"step {i} uses unknown primitive {primitive!r} (steps.{i}.primitive); the primitives are: "
                    + ", ".join(PLAN_PRIMITIVE_NAMES)
                )
    try:
        plan = PlanSkeleton.model_validate(shaped)
    except ValidationError as exc:
        raise InvalidAnswerError(f"the plan does not fit the schema: {describe_validation(exc)}") from None
    for i, step in enumerate(plan.steps):
        if step.primitive.value not in PLAN_PRIMITIVE_NAMES:
            raise InvalidAnswerError(
                f"step {i} uses primitive {step.primitive.value!r}, which plans may not use; the primitives are: "
                + ", ".join(PLAN_PRIMITIVE_NAMES)
            )
    try:
        check_plan(plan, objects)
    except InvalidPlanError as exc:
        raise InvalidAnswerError(f"the plan is invalid: {exc}") from None
    return check_params(plan, description)


def check_params(plan: PlanSkeleton, description: SceneDescription) -> PlanSkeleton:
    """The plan with its parameters in canonical form, or ``InvalidAnswerError`` naming a bad parameter.

    Only :data:`KNOWN_PARAMS` are allowed; ``place`` must be a place word the scene grounds
    (:func:`known_places`); ``tool`` must be a movable object other than the one pushed, on a push;
    ``contact`` and ``approach`` take only ``"alternate"``, on the primitives :data:`ALTERNATE_PARAMS` names.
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
            if step.primitive is not Primitive.push:
                raise InvalidAnswerError(f"step {i} ({step.label()}): only a push takes a tool")
            if isinstance(tool, str):
                tool = {o.lower(): o for o in objects}.get(tool.strip().lower(), tool)
            if not isinstance(tool, str) or tool not in objects or tool == step.object:
                others = [o for o in objects if o != step.object]
                raise InvalidAnswerError(
                    f"step {i} ({step.label()}) names tool {json.dumps(params['tool'])}, which is not another "
                    f"movable object of the scene; movable objects to use as a tool: {', '.join(others) or 'none'}"
                )
            params["tool"] = tool
        for name, primitives in ALTERNATE_PARAMS.items():
            if name not in params:
                continue
            value = params[name]
            if not isinstance(value, str) or normalise_place(value) != ALTERNATE:
                raise InvalidAnswerError(
                    f"step {i} ({step.label()}): {name} takes only {ALTERNATE!r}, got {json.dumps(value)}"
                )
            if step.primitive not in primitives or (name == "approach" and step.primitive is Primitive.push
                                                     and "tool" not in params):  # fmt: skip
                raise InvalidAnswerError(
                    f"step {i} ({step.label()}): {name} applies to "
                    + " or ".join(p.value for p in primitives)
                    + (" with a tool" if name == "approach" else "")
                )
            params[name] = ALTERNATE
        steps.append(step.model_copy(update={"params": params}))
    return plan.model_copy(update={"steps": steps})


# ---------------------------------------------------------------------------------------------- the others


def validate_reflection(content: str) -> Reflection:
    """A reflection (cause and advice) from a model answer; other keys are ignored."""
    data = _lower_keys(parse_json_object(content, expect=("cause", "advice", "reflection")))
    if isinstance(data.get("reflection"), dict):
        data = _lower_keys(data["reflection"])
    shaped: dict[str, Any] = {}
    for field, names in REFLECTION_KEYS.items():
        has, value = _pick(data, names)
        if has and value is not None:
            shaped[field] = _text(value)
    try:
        return Reflection.model_validate(shaped)
    except ValidationError as exc:
        raise InvalidAnswerError(f"the reflection does not fit the schema: {describe_validation(exc)}") from None


def _integer(value: Any) -> int | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return value
    if isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(value, str):
        m = re.fullmatch(r"\s*(?:candidate\s*#?\s*)?(-?\d+)\s*", value, flags=re.IGNORECASE)
        if m:
            return int(m.group(1))
    return None


def validate_selection(content: str, numbers: list[int]) -> tuple[int, str]:
    """The chosen candidate number (one of ``numbers``) and the reasoning from a model answer."""
    data = _lower_keys(parse_json_object(content, expect=("index", "candidate", "choice")))
    _, raw = _pick(data, ("index", "candidate", "choice", "selected", "selection"))
    index = _integer(raw)
    if index is None:
        raise InvalidAnswerError(f"'index' must be an integer candidate number, got {json.dumps(raw, default=str)}")
    if index not in numbers:
        raise InvalidAnswerError(f"index {index} is out of range: the candidates are numbered {numbers}")
    reasoning = data.get("reasoning", "")
    return index, "" if reasoning is None else _text(reasoning)


def _number(value: Any) -> float | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, str):
        try:
            value = float(value.strip())
        except ValueError:
            return None
    if isinstance(value, int | float) and math.isfinite(value):
        return float(value)
    return None


def validate_grounding(content: str, width: int, height: int) -> tuple[str, tuple[float, float], str]:
    """The region description, the pixel (u, v) inside a ``width`` x ``height`` image and the reasoning.

    The pixel may come as ``"pixel": [u, v]`` (asked for), ``"point": [u, v]``, ``{"u": .., "v": ..}`` (also
    ``x``/``y``) or ``"u"``/``"v"`` keys; numbers may be numeric strings. The region may come as ``description``.
    """
    data = _lower_keys(parse_json_object(content, expect=("pixel", "point", "region")))
    raw = data.get("pixel", data.get("point", data.get("coordinates")))
    if isinstance(raw, dict):
        inner = _lower_keys(raw)
        raw = [inner.get("u", inner.get("x")), inner.get("v", inner.get("y"))]
    if raw is None and "u" in data and "v" in data:
        raw = [data["u"], data["v"]]
    if not isinstance(raw, list | tuple) or len(raw) != 2:
        raise InvalidAnswerError(f"'pixel' must be a list of two numbers [u, v], got {json.dumps(raw, default=str)}")
    pixel: list[float] = []
    for name, value in zip(("u", "v"), raw, strict=True):
        number = _number(value)
        if number is None:
            raise InvalidAnswerError(f"pixel {name} must be a finite number, got {json.dumps(value, default=str)}")
        pixel.append(number)
    u, v = pixel
    if not (0 <= u <= width - 1 and 0 <= v <= height - 1):
        raise InvalidAnswerError(
            f"pixel ({u:g}, {v:g}) is outside the {width}x{height} image: u must be in 0..{width - 1} and v in "
            f"0..{height - 1}"
        )
    region = data.get("region", data.get("description", ""))
    if not isinstance(region, str) or not region.strip():
        raise InvalidAnswerError(f"'region' must be a short description of the region, got {json.dumps(region)}")
    reasoning = data.get("reasoning", "")
    return region.strip(), (u, v), "" if reasoning is None else _text(reasoning)


#: How a model may name the image it pointed into; anything else (or nothing) is the main 'scene' view.
_VIEW_WORDS = {"top": "top", "top-down": "top", "topdown": "top", "top view": "top", "2": "top", "image 2": "top"}


def grounding_view(content: str, views: list[str]) -> str:
    """The view a grounding answer's pixel is in: its ``view`` (also ``image``/``camera``) when the observation has
    that view, else the main one. 'top', 'top-down', 2 and 'image 2' mean the top view; the rest the scene view."""
    data = _lower_keys(parse_json_object(content, expect=("pixel", "point", "region")))
    raw = data.get("view", data.get("image", data.get("camera")))
    word = _VIEW_WORDS.get(str(raw).strip().lower(), "scene") if raw is not None else "scene"
    if word not in views:
        raise InvalidAnswerError(f"the answer points into the {word!r} view, but only {', '.join(views)} were sent")
    return word


def ground_on_table(u: float, v: float, observation_camera: Any, description: SceneDescription) -> tuple[float, float]:
    """Where the ray through pixel (u, v) meets the table plane (x, y); ``InvalidAnswerError`` outside the table.

    ``observation_camera`` is the observation's :class:`CameraInfo` (intrinsics and camera-to-world extrinsics).
    A point more than :data:`WORKSPACE_MARGIN_M` outside the table's bounds, or a ray that never meets the
    table plane in front of the camera, is off the workspace.
    """
    camera = camera_spec(observation_camera)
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
