"""Static checks of docker-compose.yml, the Dockerfile and .env.example (no Docker engine needed).

``scripts/compose-smoke`` runs the stack for real in CI (docs/compose.md); these checks catch most mistakes
in a second: the file parses and compose v1 can read it; every module, command, port and variable it names
exists and agrees with the services' settings; only the gateway is published (on loopback by default);
the internal services sit on an internal network; Redis is password-protected and persisted in a named
volume; every healthcheck checks readiness; ordering uses ``service_healthy``; the twin workers scale.
"""

from __future__ import annotations

import importlib
import re
import subprocess
from pathlib import Path

import pytest
import yaml
from pydantic import AliasChoices
from pydantic_settings import BaseSettings

from adaptpnp_cli.cli import SERVICES, build_parser
from services.common.auth import InternalAuthSettings

ROOT = Path(__file__).resolve().parents[2]
COMPOSE_TEXT = (ROOT / "docker-compose.yml").read_text()
COMPOSE = yaml.safe_load(COMPOSE_TEXT)
SERVICES_YAML: dict[str, dict] = COMPOSE["services"]
APP_SERVICES = [n for n in SERVICES_YAML if n != "redis"]
HTTP_SERVICES = ["gateway", "planner", "twin", "executor"]
WORKERS = ["gateway-worker", "twin-worker"]
#: Read by every process, not by one service's settings: the service-to-service token (InternalAuthSettings).
SHARED_SETTINGS = [InternalAuthSettings]
#: Read by no settings class: the OpenAI SDK's own variable.
SDK_ENV = {"OPENAI_API_KEY"}
_VAR = re.compile(r"\$\{(?P<name>[A-Z0-9_]+)(?:(?P<op>:-|:\?)(?P<arg>[^}]*))?\}")


def _resolve(value: object) -> str:
    """A value as compose would interpolate it with nothing set: defaults taken, required ones as ``<NAME>``."""

    def sub(m: re.Match[str]) -> str:
        return m.group("arg") if m.group("op") == ":-" else f"<{m.group('name')}>"

    return _VAR.sub(sub, str(value))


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


def _health(name: str) -> str:
    test = SERVICES_YAML[name]["healthcheck"]["test"]
    return " ".join(test) if isinstance(test, list) else test


def test_compose_parses_and_has_every_part() -> None:
    assert {"redis", "gateway", "gateway-worker", "planner", "twin", "twin-worker", "executor"} <= set(SERVICES_YAML)


def test_compose_v1_can_read_it() -> None:
    """docker-compose 1.29 (what CI runs) rejects top-level keys outside the v1-era set, ``name:`` among them."""
    extra = {k for k in COMPOSE if not k.startswith("x-")} - {"services", "networks", "volumes", "secrets", "configs"}
    assert not extra, f"compose v1 rejects top-level {sorted(extra)}; set the project name in .env instead"
    assert "version" not in COMPOSE, "the version key is obsolete in v2 and changes v1's parsing"


@pytest.mark.parametrize("name", APP_SERVICES)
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


@pytest.mark.parametrize("name", APP_SERVICES)
def test_environment_variables_exist_in_settings(name: str) -> None:
    env = SERVICES_YAML[name].get("environment", {})
    shared = set().union(*(_env_names(cls) for cls in SHARED_SETTINGS))
    known = _known_env()[_role(name)] | shared | SDK_ENV
    unknown = sorted(set(env) - known)
    assert not unknown, f"{name} sets variables no setting reads: {unknown}"


def test_only_the_gateway_is_published_on_loopback_by_default() -> None:
    published = {n: s["ports"] for n, s in SERVICES_YAML.items() if s.get("ports")}
    assert set(published) == {"gateway"}, (
        f"only the gateway may publish a port, not {sorted(set(published) - {'gateway'})}"
    )
    (spec,) = published["gateway"]
    host_ip, _host_port, container_port = _resolve(spec).split(":")
    assert host_ip == "127.0.0.1", "the gateway must bind to loopback unless GATEWAY_BIND says otherwise"
    assert "${GATEWAY_BIND:-127.0.0.1}" in spec
    env = {k: _resolve(v) for k, v in SERVICES_YAML["gateway"]["environment"].items()}
    assert int(container_port) == int(env["GATEWAY_PORT"]) == _settings_class("gateway")().port


def test_internal_services_sit_on_an_internal_network() -> None:
    networks = COMPOSE["networks"]
    internal = {n for n, spec in networks.items() if (spec or {}).get("internal")}
    assert internal == {"backend"}
    for name, spec in SERVICES_YAML.items():
        nets = set(spec.get("networks") or [])
        assert "backend" in nets, f"{name} is not on the backend network"
        outside = nets - internal
        allowed = {"gateway": {"frontend"}, "planner": {"egress"}}.get(name, set())
        assert outside <= allowed, f"{name} is on non-internal networks {sorted(outside - allowed)}"
    assert not any(
        SERVICES_YAML[n].get("ports") for n in SERVICES_YAML if "egress" in (SERVICES_YAML[n].get("networks") or [])
    )


def test_redis_requires_a_password_and_persists_in_a_named_volume() -> None:
    redis = SERVICES_YAML["redis"]
    cmd = " ".join(redis["command"])
    assert '--requirepass "$$REDIS_PASSWORD"' in cmd
    assert "--appendonly yes" in cmd and "--dir /data" in cmd
    # Debian's redis-server keeps protected mode on and binds loopback: both must be explicit.
    assert "--protected-mode no" in cmd and "--bind 0.0.0.0" in cmd
    assert redis["environment"]["REDIS_PASSWORD"].startswith("${REDIS_PASSWORD:?"), "the password must be required"
    (volume,) = redis["volumes"]
    source, target = volume.split(":")[:2]
    assert target == "/data" and source in COMPOSE["volumes"], "the append-only file must live in a named volume"
    assert _resolve(redis["image"]) == "redis:7-alpine"


@pytest.mark.parametrize("name", ["gateway", "gateway-worker", "twin", "twin-worker"])
def test_redis_clients_carry_the_password(name: str) -> None:
    url = SERVICES_YAML[name]["environment"]["REDIS_URL"]
    assert _resolve(url) == "redis://:<REDIS_PASSWORD>@redis:6379/0"


def test_secrets_are_required_and_passed() -> None:
    gateway = SERVICES_YAML["gateway"]["environment"]
    assert gateway["GATEWAY_API_KEYS"].startswith("${GATEWAY_API_KEYS:?")
    # The internal services bind off loopback in their containers, so they require the token (issue 14).
    for name in ["gateway", "gateway-worker", "planner", "twin", "executor"]:
        token = SERVICES_YAML[name]["environment"]["ADAPTPNP_INTERNAL_TOKEN"]
        assert token.startswith("${ADAPTPNP_INTERNAL_TOKEN:?"), f"{name} must get the internal token"
    assert "ADAPTPNP_INTERNAL_TOKEN" not in SERVICES_YAML["twin-worker"]["environment"], "it calls no service"


def test_env_example_documents_every_variable() -> None:
    example = (ROOT / ".env.example").read_text()
    documented = set(re.findall(r"^#? ?([A-Z][A-Z0-9_]+)=", example, flags=re.M))
    used = {m.group("name") for m in _VAR.finditer(COMPOSE_TEXT)}
    assert used - documented == set(), f".env.example does not document {sorted(used - documented)}"
    assert "COMPOSE_PROJECT_NAME=adaptpnp" in example


@pytest.mark.parametrize("service", HTTP_SERVICES)
def test_http_healthchecks_check_readiness(service: str) -> None:
    spec = SERVICES_YAML[service]
    env = {k: _resolve(v) for k, v in spec["environment"].items()}
    port = int(env[f"{service.upper()}_PORT"])
    assert port == _settings_class(service)().port, "compose and the settings default disagree on the port"
    health = _health(service)
    assert f"127.0.0.1:{port}/readyz" in health, f"{service}'s healthcheck must ask /readyz, not /healthz"
    assert "urlopen" in health  # raises on a 503, so a not-ready service fails the check


@pytest.mark.parametrize("name", WORKERS)
def test_worker_healthchecks_ping_the_worker_itself(name: str) -> None:
    module = SERVICES_YAML[name]["command"][2]
    assert f"celery -A {module} inspect ping" in _health(name) and "-d celery@$$HOSTNAME" in _health(name)


def test_redis_healthcheck_authenticates() -> None:
    health = _health("redis")
    assert 'REDISCLI_AUTH="$$REDIS_PASSWORD"' in health and "ping" in health and "PONG" in health


@pytest.mark.parametrize("name", APP_SERVICES)
def test_processes_get_an_init_and_a_bounded_grace_period(name: str) -> None:
    spec = SERVICES_YAML[name]
    assert spec["init"] is True, "docker-init forwards SIGTERM and reaps children"
    assert spec["stop_grace_period"] == "30s"


def test_images_come_from_variables_with_official_defaults() -> None:
    for name in APP_SERVICES:
        build = SERVICES_YAML[name]["build"]
        assert _resolve(build["args"]["BASE_IMAGE"]) == "python:3.11-slim"
        assert _resolve(SERVICES_YAML[name]["image"]) == "adaptpnp:latest"
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert "ARG BASE_IMAGE=python:3.11-slim\nFROM ${BASE_IMAGE}" in dockerfile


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


def test_dockerfile_copies_every_package_it_installs() -> None:
    text = (ROOT / "Dockerfile").read_text()
    packages = sorted(p.name for p in ROOT.iterdir() if (p / "__init__.py").exists() and p.name != "tests")
    for package in packages:
        assert f"COPY {package} ./{package}" in text, f"the image would lack the {package} package"
    assert "--find-links /tmp/wheelhouse" in text and "pip install ." in text


def test_smoke_script_is_valid_bash() -> None:
    script = ROOT / "scripts" / "compose-smoke"
    assert script.stat().st_mode & 0o111, "scripts/compose-smoke must be executable"
    subprocess.run(["bash", "-n", str(script)], check=True)
