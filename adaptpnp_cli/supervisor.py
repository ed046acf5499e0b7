"""``adaptpnp up``: the distributed stack as processes on this machine.

Starts the four HTTP services (uvicorn) and the Celery workers (episode jobs, twin sampling)
against one Redis, waits until the gateway is ready, and stops every process (and its
children) on Ctrl-C or SIGTERM, or when any of them dies.

Every process gets the stack's internal token ``ADAPTPNP_INTERNAL_TOKEN`` (a random one when none
is set, so the planner, twin and executor answer only the gateway and its workers) and inherits
``GATEWAY_API_KEYS``; bound beyond loopback, the stack refuses to start without API keys.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import httpx
from pydantic import AliasChoices, Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from services.common.auth import INTERNAL_TOKEN_ENV, new_token


class StackConfig(BaseSettings):
    """Where the stack's processes listen and how many workers run. Each field reads its environment variable."""

    model_config = SettingsConfigDict(extra="ignore", populate_by_name=True)

    redis_url: str = Field(
        default="redis://127.0.0.1:6379/0",
        validation_alias=AliasChoices("REDIS_URL", "redis_url"),
        description="Redis for records, Celery broker and results.",
    )
    host: str = Field(
        default="127.0.0.1", validation_alias=AliasChoices("ADAPTPNP_HOST", "host"), description="Bind address."
    )
    gateway_port: int = Field(
        default=8000, validation_alias=AliasChoices("GATEWAY_PORT", "gateway_port"), description="Gateway port."
    )
    planner_port: int = Field(
        default=8001, validation_alias=AliasChoices("PLANNER_PORT", "planner_port"), description="Planner port."
    )
    twin_port: int = Field(
        default=8002, validation_alias=AliasChoices("TWIN_PORT", "twin_port"), description="Twin port."
    )
    executor_port: int = Field(
        default=8003, validation_alias=AliasChoices("EXECUTOR_PORT", "executor_port"), description="Executor port."
    )
    twin_workers: int = Field(
        default=2,
        ge=1,
        validation_alias=AliasChoices("ADAPTPNP_TWIN_WORKERS", "twin_workers"),
        description="Twin worker processes.",
    )
    gateway_workers: int = Field(
        default=1,
        ge=1,
        validation_alias=AliasChoices("ADAPTPNP_GATEWAY_WORKERS", "gateway_workers"),
        description="Episode-job worker processes.",
    )
    log_dir: Path | None = Field(
        default=None, description="Directory for per-process logs; None: inherit the terminal."
    )
    ready_timeout_s: float = Field(default=90.0, description="How long to wait for the gateway to become ready.")
    flower_port: int | None = Field(
        default=None,
        ge=1,
        le=65535,
        validation_alias=AliasChoices("ADAPTPNP_FLOWER_PORT", "flower_port"),
        description="Start Flower (Celery's monitor, the optional extra `flower`) on this port; the workers then "
        "send task events. Unset: no Flower (`adaptpnp up --flower` sets 5555).",
    )

    @classmethod
    def from_env(cls) -> StackConfig:
        """Defaults as the environment sets them."""
        return cls()

    def url(self, port: int) -> str:
        """Base URL of a service on this host."""
        return f"http://{self.host}:{port}"

    def environment(self) -> dict[str, str]:
        """Environment every process of the stack gets: one Redis, each service's port and its peers' URLs."""
        return {
            "REDIS_URL": self.redis_url,
            "GATEWAY_HOST": self.host,
            "GATEWAY_PORT": str(self.gateway_port),
            "PLANNER_HOST": self.host,
            "PLANNER_PORT": str(self.planner_port),
            "TWIN_HOST": self.host,
            "TWIN_PORT": str(self.twin_port),
            "EXECUTOR_HOST": self.host,
            "EXECUTOR_PORT": str(self.executor_port),
            "GATEWAY_PLANNER_URL": self.url(self.planner_port),
            "GATEWAY_TWIN_URL": self.url(self.twin_port),
            "GATEWAY_EXECUTOR_URL": self.url(self.executor_port),
            "TWIN_MODE": "celery",
        }

    def commands(self) -> dict[str, list[str]]:
        """The command line of every process, by name."""
        py = sys.executable

        def http(service: str, port: int) -> list[str]:
            # `adaptpnp serve`: uvicorn with the project's log lines (JSON with the task ids; ADAPTPNP_LOG_FORMAT)
            return [
                py, "-m", "adaptpnp_cli.cli", "serve", service,
                "--host", self.host, "--port", str(port), "--log-level", "info",
            ]  # fmt: skip

        events = ["-E"] if self.flower_port is not None else []  # task events for Flower
        flower: dict[str, list[str]] = {}
        if self.flower_port is not None:
            app = ["-A", "services.gateway.worker", "flower", f"--address={self.host}", f"--port={self.flower_port}"]
            flower["flower"] = [py, "-m", "celery", *app]
        return {
            "planner": http("planner", self.planner_port),
            "executor": http("executor", self.executor_port),
            "twin": http("twin", self.twin_port),
            "gateway": http("gateway", self.gateway_port),
            "twin-worker": [
                py,
                "-m",
                "celery",
                "-A",
                "services.twin.worker",
                "worker",
                "-Q",
                "twin",
                "--pool",
                "prefork",
                "-c",
                str(self.twin_workers),
                "-n",
                "twin@%h",
                "--loglevel",
                "INFO",
                "--without-gossip",
                "--without-mingle",
                *events,
            ],
            "gateway-worker": [
                py,
                "-m",
                "celery",
                "-A",
                "services.gateway.worker",
                "worker",
                "-Q",
                "episodes",
                "--pool",
                "prefork",
                "-c",
                str(self.gateway_workers),
                "-n",
                "episodes@%h",
                "--loglevel",
                "INFO",
                "--without-gossip",
                "--without-mingle",
                *events,
            ],
            **flower,
        }


@dataclass
class _Proc:
    name: str
    popen: subprocess.Popen[bytes]
    log: IO[bytes] | None


class Stack:
    """Supervises the stack's processes."""

    def __init__(self, config: StackConfig, extra_env: dict[str, str] | None = None) -> None:
        self.config = config
        self.extra_env = extra_env or {}
        self.procs: list[_Proc] = []
        self._stopping = False
        self._token: str | None = None
        self._metrics_dir: str | None = None

    def process_environment(self) -> dict[str, str]:
        """The environment of every process: ours, the stack's settings, ``extra_env``, and one internal token.

        The token is the one set in ``ADAPTPNP_INTERNAL_TOKEN``, or a random one made once per stack (never
        printed), so the planner, twin and executor answer only the gateway and its workers.
        """
        env = {**os.environ, **self.config.environment(), **self.extra_env}
        if not env.get("PROMETHEUS_MULTIPROC_DIR"):
            # every process writes its metrics here, so /metrics shows the Celery workers' job counters too
            self._metrics_dir = self._metrics_dir or tempfile.mkdtemp(prefix="adaptpnp-metrics-")
            env["PROMETHEUS_MULTIPROC_DIR"] = self._metrics_dir
        if not env.get(INTERNAL_TOKEN_ENV, "").strip():
            self._token = self._token or new_token()
            env[INTERNAL_TOKEN_ENV] = self._token
        return env

    def start(self) -> None:
        """Start every process (each in its own process group, so its children stop with it)."""
        env = self.process_environment()
        if self.config.log_dir is not None:
            self.config.log_dir.mkdir(parents=True, exist_ok=True)
        for name, cmd in self.config.commands().items():
            log = open(self.config.log_dir / f"{name}.log", "ab") if self.config.log_dir else None  # noqa: SIM115
            popen = subprocess.Popen(
                cmd, env=env, stdout=log, stderr=subprocess.STDOUT if log else None, start_new_session=True
            )
            self.procs.append(_Proc(name, popen, log))
            print(f"[up] started {name} (pid {popen.pid})", flush=True)

    def exposure_refusal(self) -> str | None:
        """Why the stack must not start on its host (beyond loopback without API keys), or ``None``."""
        from services.common.auth import ExposureError, check_exposure
        from services.gateway.auth import KeyFileError, Keyring
        from services.gateway.settings import GatewaySettings

        try:
            keys = Keyring.from_settings(GatewaySettings(**self._gateway_overrides()))
            check_exposure("stack", self.config.host, protected=keys.enabled, variable="GATEWAY_API_KEYS")
        except (ExposureError, KeyFileError) as exc:
            return str(exc)
        return None

    def _gateway_overrides(self) -> dict[str, str]:
        names = {"GATEWAY_API_KEYS": "api_keys", "GATEWAY_API_KEYS_FILE": "api_keys_file"}
        return {field: self.extra_env[env] for env, field in names.items() if env in self.extra_env}

    def wait_ready(self) -> bool:
        """Poll the gateway's /readyz until every dependency answers, a process dies, or the timeout passes."""
        url = self.config.url(self.config.gateway_port) + "/readyz"
        deadline = time.monotonic() + self.config.ready_timeout_s
        last = ""
        while time.monotonic() < deadline:
            dead = self.dead()
            if dead:
                print(f"[up] {dead} exited during start-up; see its log", file=sys.stderr, flush=True)
                return False
            try:
                r = httpx.get(url, timeout=2.0)
                if r.status_code == 200:
                    return True
                last = r.text
            except httpx.HTTPError as exc:
                last = str(exc)
            time.sleep(0.5)
        print(f"[up] gateway not ready after {self.config.ready_timeout_s:.0f} s: {last}", file=sys.stderr, flush=True)
        return False

    def dead(self) -> str | None:
        """Name of a process that has exited, if any."""
        for proc in self.procs:
            if proc.popen.poll() is not None:
                return f"{proc.name} (exit {proc.popen.returncode})"
        return None

    def stop(self, timeout_s: float = 15.0) -> None:
        """SIGTERM every process group, then SIGKILL whatever is left after the timeout."""
        self._stopping = True
        for proc in reversed(self.procs):
            if proc.popen.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.popen.pid, signal.SIGTERM)
        deadline = time.monotonic() + timeout_s
        for proc in self.procs:
            remaining = max(0.1, deadline - time.monotonic())
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.popen.wait(timeout=remaining)
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(proc.popen.pid, signal.SIGKILL)  # children of a worker that outlived it
            if proc.log:
                proc.log.close()
        print("[up] stopped", flush=True)

    def run_forever(self) -> int:
        """``adaptpnp up``: start, report readiness, supervise until a signal or a crash."""

        def _signal(signum: int, _frame: object) -> None:
            raise KeyboardInterrupt

        signal.signal(signal.SIGTERM, _signal)
        refusal = self.exposure_refusal()
        if refusal is not None:
            print(f"[up] {refusal}", file=sys.stderr, flush=True)
            return 2
        self.start()
        try:
            if not self.wait_ready():
                return 2
            c = self.config
            print(
                f"[up] ready: gateway {c.url(c.gateway_port)}  planner {c.url(c.planner_port)}  "
                f"twin {c.url(c.twin_port)}  executor {c.url(c.executor_port)}  (Ctrl-C stops all)",
                flush=True,
            )
            while True:
                dead = self.dead()
                if dead:
                    print(f"[up] {dead} died; stopping the stack", file=sys.stderr, flush=True)
                    return 2
                time.sleep(0.5)
        except KeyboardInterrupt:
            return 0
        finally:
            self.stop()
