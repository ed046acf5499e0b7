"""``docs/benchmarks.md`` from the registry: the task section generated from the task docstrings, and a run's
measured results embedded unedited.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

from adaptpnp_cli.bench.paper import PAPER_TABLE_II, PAPER_TRIALS, TASK_ORDER
from adaptpnp_cli.bench.reports import label, results_markdown

#: Docstring section headings every task module must have (a heading may carry a parenthesised note).
REQUIRED_SECTIONS: tuple[str, ...] = ("Description", "Randomisation", "Success condition")

DOCS_PATH = Path(__file__).resolve().parent.parent.parent / "docs" / "benchmarks.md"
DOCS_BEGIN = "<!-- tasks:begin -->\n"
DOCS_END = "<!-- tasks:end -->"


# ------------------------------------------------------------------------------ task docs from the registry


def docstring_sections(doc: str) -> dict[str, str]:
    """A task docstring's sections: unindented heading lines, each followed by its indented body.

    The first paragraph is the summary (key ``""``). A heading's parenthesised note stays out of the key:
    ``"Randomisation (per seed, uniform)"`` is section ``"Randomisation"`` whose text starts with
    ``"(per seed, uniform)"``. Bodies are joined into one line.
    """
    sections: dict[str, list[str]] = {"": []}
    current = ""
    in_summary = True
    for line in (doc or "").strip("\n").splitlines():
        if in_summary:
            if line.strip():
                sections[""].append(line.strip())
                continue
            in_summary = False
            continue
        if line.strip() and not line[0].isspace():
            current = line.strip()
            sections.setdefault(current, [])
        elif line.strip():
            sections.setdefault(current, []).append(line.strip())
    out: dict[str, str] = {}
    for heading, body in sections.items():
        name, note = heading, ""
        if heading.endswith(")") and "(" in heading:
            name, note = heading.split("(", 1)
            note = f"({note}"
        text = " ".join(body)
        out[name.strip()] = f"{note} {text}".strip()
    return out


def task_sections(name: str) -> dict[str, str]:
    """The docstring sections of a registered task's module."""
    import importlib

    return docstring_sections(importlib.import_module(f"adaptpnp.benchmarks.{name}").__doc__ or "")


def _section(sections: dict[str, str], prefix: str) -> str:
    for key, value in sections.items():
        if key.lower().startswith(prefix.lower()):
            return value
    return ""


def tasks_markdown(names: Iterable[str] | None = None) -> str:
    """The task section of ``docs/benchmarks.md``, generated from the registry and the task docstrings."""
    from adaptpnp.benchmarks import REGISTRY

    order = {t: i for i, t in enumerate(TASK_ORDER)}
    names = sorted(names if names is not None else REGISTRY, key=lambda t: (order.get(t, len(order)), t))
    lines = [
        "| task | kind | what it is | paper AdaptPNP |",
        "| --- | --- | --- | --- |",
    ]
    for n in names:
        t = REGISTRY[n]
        paper = PAPER_TABLE_II["AdaptPNP"].get(n)
        lines.append(f"| `{n}` | {t.kind} | {t.description} | {'-' if paper is None else f'{paper}/{PAPER_TRIALS}'} |")
    missing = [t for t in TASK_ORDER if t not in REGISTRY]
    if missing:
        lines += ["", f"Not yet registered: {', '.join(f'`{t}`' for t in missing)}."]
    for n in names:
        s = task_sections(n)
        lines += ["", f"### {label(n)} (`{n}`)", ""]
        if s.get(""):
            lines += [s[""], ""]
        for heading in ("Description", "Randomisation", "Success condition", "Deviation"):
            body = _section(s, heading)
            lines.append(f"- **{heading}**: {body or '(not stated)'}")
    return "\n".join(lines) + "\n"


def refresh_docs(path: Path = DOCS_PATH) -> bool:
    """Rewrite the generated task section of ``docs/benchmarks.md``; True when it changed."""
    text = path.read_text()
    head, rest = text.split(DOCS_BEGIN, 1)
    _, tail = rest.split(DOCS_END, 1)
    new = f"{head}{DOCS_BEGIN}{tasks_markdown()}{DOCS_END}{tail}"
    if new != text:
        path.write_text(new)
        return True
    return False


RESULTS_BEGIN = "<!-- results:begin -->\n"
RESULTS_END = "<!-- results:end -->"


def embed_results(results_json: Path, path: Path = DOCS_PATH) -> None:
    """Put a run's ``results.md`` (table, command, machine, times) into the doc's measured-results section, as is."""
    results = json.loads(Path(results_json).read_text())
    body = results_markdown(results).split("\n", 2)[2]  # without the "# Benchmark results" heading
    text = path.read_text()
    head, rest = text.split(RESULTS_BEGIN, 1)
    _, tail = rest.split(RESULTS_END, 1)
    path.write_text(f"{head}{RESULTS_BEGIN}{body.strip()}\n{RESULTS_END}{tail}")
