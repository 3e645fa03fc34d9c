"""Starts the real pieces (broker, service processes) for tests, benchmarks and tools."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

from shared import topics
from shared.broker import BrokerFiles, LocalBroker, die_with_parent
from shared.bus import Bus
from shared.config import REPO_ROOT, BusSettings
from shared.messages import Availability, ServiceStatus


def bus_env(files: BrokerFiles, cell: str = "cell1") -> dict[str, str]:
    """Environment that points a service process at this broker."""
    return {"NOCODE_BUS__PORT": str(files.port), "NOCODE_BUS__WS_PORT": str(files.ws_port),
            "NOCODE_BUS__TLS_PORT": str(files.tls_port), "NOCODE_BUS__CA_FILE": str(files.ca_file),
            "NOCODE_BUS__SECRETS_DIR": str(files.secrets_dir), "NOCODE_CELL": cell,
            "NOCODE_BUS__RECONNECT_MAX_S": "2"}


def bus_settings(files: BrokerFiles, **overrides) -> BusSettings:
    return BusSettings(port=files.port, ws_port=files.ws_port, tls_port=files.tls_port, ca_file=files.ca_file,
                       secrets_dir=files.secrets_dir,
                       reconnect_max_s=2, **overrides)


class ServiceProcess:
    """`python -m services.<name>` as a child process, with its output kept in a log file."""

    def __init__(self, name: str, files: BrokerFiles, cell: str = "cell1", env: dict[str, str] | None = None,
                 log_dir: Path | None = None):
        self.name, self.files, self.cell = name, files, cell
        # a bridge here keeps its emergency stop beside its broker: a test's stop never latches another run's
        self.env = {**os.environ, **bus_env(files, cell), "NOCODE_ESTOP_LATCH_DIR": str(files.root / "estop"),
                    "PYTHONUNBUFFERED": "1", "PYTHONFAULTHANDLER": "1", **(env or {})}  # a crash's stacks, imports too
        self.log_path = (log_dir or files.root) / f"{name}-{cell}.log"
        self.process: subprocess.Popen | None = None

    def start(self) -> ServiceProcess:
        log = open(self.log_path, "ab")
        self.process = subprocess.Popen([sys.executable, "-m", f"services.{self.name}"], cwd=REPO_ROOT,
                                        env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                        preexec_fn=die_with_parent)
        return self

    def wait_online(self, timeout_s: float = 60.0) -> None:
        """Block until the service's retained status says online. A service that exits is reported at once; the
        wait for one still starting is long because a suite run on this shared machine had the simulator not
        online within 20 s."""
        online = threading.Event()
        watcher = Bus(bus_settings(self.files), self.cell, "cli", persistent=False)

        def on_status(status: ServiceStatus, topic: str) -> None:
            if status.availability is Availability.online:
                online.set()

        watcher.subscribe(topics.STATUS, on_status, publisher=self.name)
        watcher.start(wait_s=10)
        try:
            deadline = time.monotonic() + timeout_s
            while not online.wait(0.1):
                if self.process.poll() is not None:
                    raise RuntimeError(f"{self.name} exited with {self.process.returncode}:\n{self.output()}")
                if time.monotonic() > deadline:
                    raise RuntimeError(f"{self.name} not online within {timeout_s} s:\n{self.output()}")
        finally:
            watcher.close(publish_offline=False)

    def output(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def stop(self, timeout_s: float = 10.0) -> int | None:
        if self.process is None:
            return None
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        return self.process.returncode


class ProcessCell:
    """Services as processes on their own broker: `start(names, env)` starts them and waits until they are
    online; leaving stops them (last first) and the broker."""

    def __init__(self, root: Path):
        self.root = Path(root)
        self.procs: list[ServiceProcess] = []
        self.broker: LocalBroker | None = None

    def start(self, names, env: dict[str, dict[str, str]]) -> None:
        self.broker = LocalBroker.on_free_ports(self.root / "broker").start()
        try:
            for name in names:
                self.procs.append(ServiceProcess(name, self.broker.files, env=env.get(name)).start())
            for proc in self.procs:
                proc.wait_online()
            self.bus_settings = bus_settings(self.broker.files)
        except BaseException:
            self.__exit__()
            raise

    def __exit__(self, *exc) -> None:
        for proc in reversed(self.procs):
            proc.stop()
        self.procs.clear()
        if self.broker is not None:
            self.broker.stop()
            self.broker = None


__all__ = ["LocalBroker", "ProcessCell", "ServiceProcess", "bus_env", "bus_settings"]
