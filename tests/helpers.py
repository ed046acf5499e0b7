"""Test helpers shared across suites: free ports, a private redis-server and ``adaptpnp up`` as a subprocess.

Tests never touch a Redis database they did not create: anything needing a real Redis
starts its own server on a free loopback port.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import psutil
import redis


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def private_redis(timeout_s: float = 10.0) -> Iterator[str]:
    """Start ``redis-server`` on a free port with no persistence; yield its URL; stop it afterwards."""
    binary = shutil.which("redis-server")
    if binary is None:
        raise RuntimeError("redis-server is not installed; install Debian's redis-server package to run this test")
    port = free_port()
    proc = subprocess.Popen(
        [binary, "--port", str(port), "--bind", "127.0.0.1", "--save", "", "--appendonly", "no", "--daemonize", "no"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    url = f"redis://127.0.0.1:{port}/0"
    try:
        deadline = time.monotonic() + timeout_s
        client = redis.Redis.from_url(url)
        while True:
            try:
                client.ping()
                break
            except redis.ConnectionError:
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise RuntimeError(f"private redis-server on port {port} did not start") from None
                time.sleep(0.05)
        yield url
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()


class UpStack:
    """``adaptpnp up`` (the four services, the episode worker, ``twin_workers`` twin workers) as a subprocess on
    free loopback ports against ``redis_url``, its keys under a fresh ``label``-prefix; ``start()`` waits for
    ``[up] ready``, ``stop()`` sends SIGTERM and reaps every child. ``env`` adds or overrides variables (an
    internal token is set unless ``env`` names one, so a test can ask the executor for its episodes)."""

    def __init__(
        self,
        redis_url: str,
        log_dir: Path,
        artifacts: Path,
        *,
        label: str = "rel",
        twin_workers: int = 2,
        env: dict[str, str] | None = None,
    ) -> None:
        self.redis_url = redis_url
        self.redis = redis.Redis.from_url(redis_url)
        self.log_dir = log_dir
        self.twin_workers = twin_workers
        self.prefix = f"{label}-{uuid.uuid4().hex[:8]}"
        self.ports = {name: free_port() for name in ("gateway", "planner", "twin", "executor")}
        self.gateway = self.url("gateway")
        self.executor = self.url("executor")
        self.env = {
            **os.environ,
            "REDIS_URL": redis_url,
            "GATEWAY_KEY_PREFIX": self.prefix,
            "TWIN_KEY_PREFIX": self.prefix,
            "GATEWAY_ARTIFACT_DIR": str(artifacts),
            "ADAPTPNP_INTERNAL_TOKEN": uuid.uuid4().hex,
            **(env or {}),
        }
        self.proc: subprocess.Popen[bytes] | None = None
        self.lines: list[str] = []  # what ``adaptpnp up`` itself printed
        self.ready_s = 0.0

    def url(self, service: str) -> str:
        return f"http://127.0.0.1:{self.ports[service]}"

    def start(self, timeout_s: float = 150.0) -> None:
        cmd = [sys.executable, "-m", "adaptpnp_cli.cli", "up", "--twin-workers", str(self.twin_workers)]
        cmd += ["--log-dir", str(self.log_dir)]
        for name, port in self.ports.items():
            cmd += [f"--{name}-port", str(port)]
        t0 = time.monotonic()
        self.lines = []
        proc = subprocess.Popen(
            cmd, env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True
        )
        self.proc = proc

        def pump() -> None:
            assert proc.stdout is not None
            for raw in proc.stdout:
                self.lines.append(raw.decode(errors="replace"))

        threading.Thread(target=pump, daemon=True).start()
        deadline = time.monotonic() + timeout_s
        while not any("[up] ready" in line for line in self.lines):
            if proc.poll() is not None or time.monotonic() > deadline:
                self.stop()
                raise AssertionError(f"adaptpnp up did not become ready:\n{self.logs()}")
            time.sleep(0.2)
        self.ready_s = time.monotonic() - t0

    def children(self) -> list[psutil.Process]:
        assert self.proc is not None
        return psutil.Process(self.proc.pid).children(recursive=True)

    def find(self, needle: str) -> list[psutil.Process]:
        """Child processes whose command line contains ``needle``."""
        found = []
        for p in self.children():
            try:
                if needle in " ".join(p.cmdline()):
                    found.append(p)
            except psutil.Error:
                continue
        return found

    def executor_process(self) -> psutil.Process:
        procs = self.find("serve executor") or self.find("services.executor")  # `adaptpnp serve executor`
        assert procs, "no executor process"
        return procs[0]

    def stop(self) -> None:
        if self.proc is None:
            return
        children = []
        with contextlib.suppress(psutil.Error):
            children = self.children()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=40)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
        _, alive = psutil.wait_procs(children, timeout=10)
        for p in alive:
            p.kill()

    def wait_exit(self, timeout_s: float = 60.0) -> None:
        """Wait for ``adaptpnp up`` to stop by itself (it stops the stack when a process dies)."""
        assert self.proc is not None
        self.proc.wait(timeout=timeout_s)
        self.stop()

    def logs(self, tail: int | None = 3000) -> str:
        """Every service log (the last ``tail`` characters of each; all with None), then ``adaptpnp up``'s output."""
        files = "\n".join(
            f"--- {p.name}\n{p.read_text(errors='replace')[-tail if tail else 0 :]}"
            for p in sorted(self.log_dir.glob("*.log"))
        )
        return f"{files}\n--- adaptpnp up\n{''.join(self.lines)}"
