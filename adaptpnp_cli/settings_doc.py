"""Every setting of every process, as a markdown table (``adaptpnp settings``); the README embeds it."""

from __future__ import annotations

import importlib

from pydantic import AliasChoices
from pydantic_settings import BaseSettings

#: (heading, module, class) of every settings class, in the order the README lists them.
SETTINGS_CLASSES = (
    ("Gateway", "services.gateway.settings", "GatewaySettings"),
    ("Planner", "services.planner.settings", "PlannerSettings"),
    ("Twin", "services.twin.settings", "TwinSettings"),
    ("Executor", "services.executor.settings", "ExecutorSettings"),
    ("Every service (internal token)", "services.common.auth", "InternalAuthSettings"),
    ("`adaptpnp up`", "adaptpnp_cli.supervisor", "StackConfig"),
    ("MPPI baseline (`adaptpnp bench --method mppi`)", "adaptpnp_cli.baselines.mppi", "MPPISettings"),
    ("Logs (every process)", "services.common.logging", "LogSettings"),
)


def env_names(cls: type[BaseSettings], field_name: str) -> list[str]:
    """The environment variables that set a field, as pydantic-settings reads them."""
    field = cls.model_fields[field_name]
    alias = field.validation_alias
    if isinstance(alias, AliasChoices):
        names = [c for c in alias.choices if isinstance(c, str) and c.upper() == c]
        if names:
            return names
    prefix = cls.model_config.get("env_prefix", "")
    return [f"{prefix}{field_name}".upper()]


def _default(value: object) -> str:
    if value is None:
        return "(unset)"
    text = str(getattr(value, "value", value))
    return f"`{text}`" if text else '`""`'


def settings_markdown() -> str:
    """Markdown: one table per process with variable, default and meaning."""
    parts: list[str] = []
    for heading, module, name in SETTINGS_CLASSES:
        cls = getattr(importlib.import_module(module), name)
        parts.append(f"#### {heading}\n\n| variable | default | meaning |\n| --- | --- | --- |")
        for field_name, field in cls.model_fields.items():
            env = " or ".join(f"`{n}`" for n in env_names(cls, field_name))
            desc = (field.description or "").replace("|", "\\|").replace("\n", " ")
            parts.append(f"| {env} | {_default(field.get_default(call_default_factory=True))} | {desc} |")
        parts.append("")
    return "\n".join(parts)


def refresh_readme(path: str = "README.md") -> None:
    """Rewrite the settings section of the README between its markers."""
    from pathlib import Path

    readme = Path(path)
    text = readme.read_text()
    start, end = "<!-- settings:begin -->\n", "<!-- settings:end -->"
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    readme.write_text(f"{head}{start}{settings_markdown().strip()}\n{end}{tail}")


if __name__ == "__main__":
    refresh_readme()
