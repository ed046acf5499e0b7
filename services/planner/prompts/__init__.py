"""Prompt templates of the VLM planner, shipped as package data.

Each ``*.md`` file is a :class:`string.Template` (``$name`` placeholders); :func:`render` fills one and
fails loudly when a placeholder has no value.
"""

from __future__ import annotations

from functools import cache
from importlib.resources import files
from string import Template

#: The template files: the system prompt (primitives, reasoning rules) and one per request kind (``ground.md``
#: stands alone: the grounding model gets no planner system prompt).
TEMPLATES = ("system.md", "plan.md", "reflect.md", "select.md", "ground.md")


@cache
def load(name: str) -> Template:
    """The template ``name`` (one of :data:`TEMPLATES`)."""
    if name not in TEMPLATES:
        raise KeyError(f"no prompt template {name!r}; known: {', '.join(TEMPLATES)}")
    return Template(files(__name__).joinpath(name).read_text(encoding="utf-8"))


def render(name: str, **values: object) -> str:
    """Fill template ``name`` with ``values``; ``KeyError`` names a placeholder left without a value."""
    return load(name).substitute({k: str(v) for k, v in values.items()})
