"""The ``response_format`` of each planner call: a JSON schema per call kind, or JSON mode, or plain text.

``json_schema`` (OpenAI structured outputs; vLLM guided decoding; Ollama >= 0.5 and LM Studio grammar-constrained
decoding) sends one named schema per call kind: ``plan``, ``reflection``, ``selection``, ``grounding``. The
schemas follow OpenAI's strict subset (every property required, ``additionalProperties: false``, optional values
as ``null``), and they name the scene's own values as enums (movable objects, place words, candidate numbers), so
a constrained decoder cannot even spell an unknown one. The answer is validated afterwards all the same
(:mod:`services.planner.backends.answers`): a schema is a help to the model, never a safety check.

``json_object`` (JSON mode) and ``text`` (nothing sent) are for servers without structured outputs; the
answer parser reads fenced or prose-wrapped JSON either way.
"""

from __future__ import annotations

from typing import Any, Literal

from adaptpnp.contracts import Primitive

#: The primitives a VLM plan may use (the system prompt's five; raw strokes like ``poke`` are not offered).
PLAN_PRIMITIVES: tuple[Primitive, ...] = (
    Primitive.push,
    Primitive.rotate,
    Primitive.grasp,
    Primitive.moveto,
    Primitive.release,
)
ResponseFormat = Literal["json_schema", "json_object", "text"]
#: Each format and the one to fall back to when a server rejects it (HTTP 400 naming ``response_format``).
FALLBACK: dict[str, ResponseFormat | None] = {"json_schema": "json_object", "json_object": "text", "text": None}


def _names(values: list[str]) -> dict[str, Any]:
    return {"type": "string", "enum": values} if values else {"type": "string"}


def _nullable(schema: dict[str, Any]) -> dict[str, Any]:
    return {"anyOf": [schema, {"type": "null"}]}


def _strict_object(properties: dict[str, Any]) -> dict[str, Any]:
    return {"type": "object", "properties": properties, "required": list(properties), "additionalProperties": False}


def plan_schema(objects: list[str], places: list[str]) -> dict[str, Any]:
    """A plan: ``reasoning`` then ``steps`` of ``primitive``/``object``/``params`` (the plan prompt's shape)."""
    params = _strict_object(
        {
            "place": _nullable(_names(places)),
            "tool": _nullable(_names(objects)),
            "contact": _nullable({"type": "string", "enum": ["alternate"]}),
            "approach": _nullable({"type": "string", "enum": ["alternate"]}),
        }
    )
    step = _strict_object(
        {
            "primitive": {"type": "string", "enum": [p.value for p in PLAN_PRIMITIVES]},
            "object": _nullable(_names(objects)),
            "params": params,
        }
    )
    return _strict_object({"reasoning": {"type": "string"}, "steps": {"type": "array", "items": step}})


def reflection_schema() -> dict[str, Any]:
    """A reflection: ``cause`` and ``advice``."""
    return _strict_object({"cause": {"type": "string"}, "advice": {"type": "string"}})


def selection_schema(numbers: list[int]) -> dict[str, Any]:
    """A selection: ``reasoning`` and the chosen candidate's ``index`` (one of ``numbers``)."""
    return _strict_object({"reasoning": {"type": "string"}, "index": {"type": "integer", "enum": list(numbers)}})


def grounding_schema(views: list[str] | None = None) -> dict[str, Any]:
    """A grounding: ``reasoning``, ``region`` in words, ``pixel`` [u, v] (bounds are checked afterwards) and, when
    more than one image is sent, the ``view`` the pixel is in."""
    properties: dict[str, Any] = {
        "reasoning": {"type": "string"},
        "region": {"type": "string"},
        "pixel": {"type": "array", "items": {"type": "number"}},
    }
    if views and len(views) > 1:
        properties["view"] = {"type": "string", "enum": list(views)}
    return _strict_object(properties)


def response_format(kind: ResponseFormat, name: str, schema: dict[str, Any], *, strict: bool) -> dict[str, Any] | None:
    """The request's ``response_format`` value for ``kind`` (None: send none, plain text)."""
    if kind == "json_schema":
        return {"type": "json_schema", "json_schema": {"name": name, "schema": schema, "strict": strict}}
    if kind == "json_object":
        return {"type": "json_object"}
    return None
