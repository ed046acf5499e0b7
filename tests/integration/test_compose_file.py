"""docker-compose.yml cannot run here (no Docker engine), so check everything that can be checked without one.

It parses; every module, command, port and environment variable it names exists and agrees with
the services' settings; ordering uses ``service_healthy``; the twin workers can be scaled.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest
import yaml
from pydantic import AliasChoices
from pydantic_settings import BaseSettings

from adaptpnp_cli.cli import SERVICES, build_parser

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
SERVICES_YAML: dict[str, dict] = COMPOSE["services"]


def _settings_class(service: str) -> type[BaseSettings]:
    module = importlib.import_module(f"services.{service}.settings")
    return getattr(module, f"{service.capitalize()}Settings")


def _env_names(cls: type[BaseSettings]) -> dict[str, str]:
    """Environment variable name -> field name, as pydantic-settings reads them (case-insensitive)."""
    prefix = cls.model_config.get("env_prefix", "")
    out: dict[str, str] = {}
    for name, field in cls.model_fields.items():
        alias = field.validation_alias
        if isinstance(alias, AliasChoices):
            for choice in alias.choices:
                if isinstance(choice, str) and choice.upper() == choice:
                    out[choice] = name
        out[f"{prefix}{name}".upper()] = name
    return out


def _known_env() -> dict[str, set[str]]:
    return {svc: set(_env_names(_settings_class(svc))) for svc in SERVICES}


def _role(name: str) -> str:
    """Which service's code a compose service runs."""
    return name.split("-")[0]


def _interpolated_default(value: str) -> str:
    if isinstance(value, str) and value.startswith("${") and ":-" in value:
        return value.split(":-", 1)[1].rstrip("}")
    return str(value)


def test_compose_parses_and_has_every_part() -> None:
    assert {"redis", "gateway", "gateway-worker", "planner", "twin", "twin-worker", "executor"} <= set(SERVICES_YAML)
    assert "healthcheck" in SERVICES_YAML["redis"]


@pytest.mark.parametrize("name", [n for n in SERVICES_YAML if n != "redis"])
def test_commands_name_real_entry_points(name: str) -> None:
    cmd = SERVICES_YAML[name]["command"]
    if cmd[0] == "adaptpnp":
        args = build_parser().parse_args(cmd[1:])
        assert args.service == _role(name)
        importlib.import_module(f"services.{args.service}.app").create_app  # noqa: B018
    else:
        assert cmd[:2] == ["celery", "-A"], cmd
        module = importlib.import_module(cmd[2])
        celery_app = module.app
        queue = cmd[cmd.index("-Q") + 1]
        routed = {r.get("queue") for r in (celery_app.conf.task_routes or {}).values()} | {
            celery_app.conf.task_default_queue
        }
        assert queue in routed, f"{name} consumes {queue!r} but tasks are routed to {routed}"


@pytest.mark.parametrize("name", [n for n in SERVICES_YAML if n != "redis"])
def test_environment_variables_exist_in_settings(name: str) -> None:
    env = SERVICES_YAML[name].get("environment", {})
    known = _known_env()[_role(name)] | {"OPENAI_API_KEY"}
    unknown = sorted(set(env) - known)
    assert not unknown, f"{name} sets variables no setting reads: {unknown}"


@pytest.mark.parametrize("service", ["gateway", "planner", "twin", "executor"])
def test_ports_agree_with_settings(service: str) -> None:
    spec = SERVICES_YAML[service]
    env = {k: _interpolated_default(v) for k, v in spec["environment"].items()}
    settings = _settings_class(service)(**{})
    port = int(env.get(f"{service.upper()}_PORT", settings.port))
    assert port == settings.port, "compose and the settings default disagree on the port"
    published = [p.split(":") for p in spec["ports"]]
    assert [int(p[-1]) for p in published] == [port]
    assert f":{port}/healthz" in " ".join(spec["healthcheck"]["test"])


def test_peer_urls_point_at_compose_services() -> None:
    env = SERVICES_YAML["gateway"]["environment"]
    for peer in ("planner", "twin", "executor"):
        url = env[f"GATEWAY_{peer.upper()}_URL"]
        host, port = url.removeprefix("http://").split(":")
        assert host == peer
        assert int(port) == _settings_class(peer)().port
    assert SERVICES_YAML["gateway-worker"]["environment"] == env, "the episode worker must see the gateway's settings"


def test_depends_on_waits_for_health() -> None:
    for name, spec in SERVICES_YAML.items():
        for dep, cond in (spec.get("depends_on") or {}).items():
            assert cond == {"condition": "service_healthy"}, f"{name} -> {dep}"
            assert "healthcheck" in SERVICES_YAML[dep], f"{name} waits on {dep}, which has no healthcheck"
    assert set(SERVICES_YAML["gateway"]["depends_on"]) == {"redis", "planner", "twin", "executor"}


def test_twin_worker_is_scalable() -> None:
    worker = SERVICES_YAML["twin-worker"]
    assert "container_name" not in worker and "ports" not in worker, "--scale needs no fixed name and no host port"
    assert SERVICES_YAML["twin"]["environment"]["TWIN_MODE"] == "celery"


def test_dockerfile_installs_the_package() -> None:
    text = (ROOT / "Dockerfile").read_text()
    assert "pip install ." in text and "COPY services" in text and "COPY adaptpnp" in text
