"""``adaptpnp up``'s observability wiring, without starting it: JSON-logging services, shared metrics, Flower."""

from __future__ import annotations

from adaptpnp_cli.supervisor import Stack, StackConfig


def test_services_start_through_adaptpnp_serve_and_share_a_metrics_dir() -> None:
    config = StackConfig()
    commands = config.commands()
    for service in ("gateway", "planner", "twin", "executor"):
        assert commands[service][1:5] == ["-m", "adaptpnp_cli.cli", "serve", service]
    assert "flower" not in commands
    assert "-E" not in commands["gateway-worker"]
    stack = Stack(config)
    env = stack.process_environment()
    assert env["PROMETHEUS_MULTIPROC_DIR"] == stack.process_environment()["PROMETHEUS_MULTIPROC_DIR"]


def test_flower_starts_on_the_episode_app_and_workers_send_events() -> None:
    commands = StackConfig(flower_port=5599).commands()
    assert commands["flower"][1:6] == ["-m", "celery", "-A", "services.gateway.worker", "flower"]
    assert "--port=5599" in commands["flower"]
    assert "-E" in commands["gateway-worker"] and "-E" in commands["twin-worker"]
