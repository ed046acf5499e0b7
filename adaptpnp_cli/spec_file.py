"""Scene spec files for ``adaptpnp demo --spec FILE`` and ``adaptpnp bench --spec FILE``.

A file holds either a bare scene spec (what ``adaptpnp scene export`` prints) or a whole ``POST /v1/tasks``
body (``{"instruction": ..., "scene": {"spec": {...}}, "options": {...}}``). Either way it is validated with
the same contract the gateway uses, so a file that loads here is accepted by the API.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from adaptpnp.contracts import SceneSpec


class SpecFileError(Exception):
    """A spec file that cannot be read or is not a valid scene spec (the message says what to fix)."""


def default_instruction(spec: SceneSpec) -> str:
    """An instruction for a scene that brings none: move the target object to its target pose or region."""
    target = spec.target
    where = "the translucent target pose" if target.pose is not None else "the yellow target region"
    return f"Move the {target.object.replace('_', ' ')} to {where}."


def load_spec_file(path: str | Path) -> tuple[SceneSpec, str | None, dict[str, Any]]:
    """The scene spec in ``path``, the instruction the file gives (or None) and its options (or ``{}``)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except OSError as exc:
        raise SpecFileError(f"cannot read the spec file {p}: {exc.strerror or exc}") from None
    except json.JSONDecodeError as exc:
        raise SpecFileError(f"{p} is not JSON: {exc}") from None
    if not isinstance(data, dict):
        raise SpecFileError(f"{p} must hold a JSON object: a scene spec or a POST /v1/tasks body")
    instruction: str | None = None
    options: dict[str, Any] = {}
    if "scene" in data:
        scene = data["scene"]
        if not isinstance(scene, dict) or "spec" not in scene:
            raise SpecFileError(f"{p}: 'scene' must be {{\"spec\": {{...}}}} (a benchmark scene needs no file)")
        instruction = data.get("instruction")
        options = dict(data.get("options") or {})
        data = scene["spec"]
    try:
        spec = SceneSpec.model_validate(data)
    except ValidationError as exc:
        problems = "; ".join(
            f"{'.'.join(str(x) for x in e['loc']) or 'spec'}: {e['msg']}" for e in exc.errors(include_url=False)
        )
        raise SpecFileError(f"{p} is not a valid scene spec: {problems}") from None
    return spec, instruction, options
