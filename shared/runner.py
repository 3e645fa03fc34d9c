"""Runs a service: settings, logging, the bus, a heartbeat, and a clean stop on SIGTERM/SIGINT."""

from __future__ import annotations

import faulthandler
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

from shared import topics
from shared.bus import Bus, BusError
from shared.config import ConfigError, ServiceSettings, load_settings
from shared.messages import Heartbeat

log = logging.getLogger(__name__)


class Service(Protocol):
    """A service may also have `finished`, a threading.Event it sets once its work is done (a recording
    played to its end, with `source.exit_at_end`): the process then stops as on SIGTERM and exits with 0."""

    def start(self) -> None:
        """Called once the bus is set up (subscriptions registered before connecting are fine too)."""

    def stop(self) -> None:
        """Release what the service holds (devices, files); the bus is still connected."""


def configure_logging(level: str) -> None:
    logging.basicConfig(level=level.upper(), stream=sys.stderr,
                        format="%(asctime)s %(levelname)-7s %(name)s: %(message)s")


def set_nice(nice: int) -> str | None:
    """Every thread of this process, and those it starts later, at scheduling priority `nice`; None when done,
    else why not (the threads keep theirs). Linux keeps the priority per thread, and libraries start threads
    on import (numpy's BLAS), so each is set."""
    tasks = Path("/proc/self/task")
    threads = [int(t.name) for t in tasks.iterdir()] if tasks.is_dir() else [0]
    for thread in threads:
        try:
            os.setpriority(os.PRIO_PROCESS, thread, nice)
        except ProcessLookupError:  # it ended meanwhile
            continue
        except PermissionError:
            return (f"cannot set the scheduling priority to nice {nice} (needs CAP_SYS_NICE: docker compose "
                    "cap_add SYS_NICE, or run as root); the service runs at nice "
                    f"{os.getpriority(os.PRIO_PROCESS, 0)}, and may fall behind on a busy computer")
    return None


def run_service(settings_cls: type[ServiceSettings], build: Callable[[ServiceSettings, Bus], Service]) -> int:
    """Entry point body of every service's __main__: returns the process exit code."""
    # a crash in native code (a camera SDK, a model runtime) leaves every thread's Python stack in the log:
    # a service once died of SIGSEGV at start-up with an empty log
    faulthandler.enable()
    try:
        settings = load_settings(settings_cls)
        configure_logging(settings.log_level)
        if settings.nice is not None and (why := set_nice(settings.nice)):
            log.warning("%s: %s", settings_cls.service, why)
        bus = Bus(settings.bus, settings.cell, settings_cls.service)
        service = build(settings, bus)
    except (ConfigError, BusError) as exc:
        print(f"{settings_cls.service}: {exc}", file=sys.stderr)
        return 2

    finished = getattr(service, "finished", None)  # set by a service whose work is done (see Service)
    stopping = finished or threading.Event()  # SIGTERM and SIGINT set it too
    signalled = []

    def request_stop(signum, _frame):
        signalled.append(signum)
        log.info("%s: %s received, stopping", settings_cls.service, signal.Signals(signum).name)
        stopping.set()

    signal.signal(signal.SIGTERM, request_stop)
    signal.signal(signal.SIGINT, request_stop)

    started = time.monotonic()
    try:
        service.start()
    except ConfigError as exc:
        print(f"{settings_cls.service}: {exc}", file=sys.stderr)
        return 2
    bus.start()
    log.info("%s: running in cell %s, broker %s:%s", settings_cls.service, settings.cell, settings.bus.host,
             settings.bus.port)
    while not stopping.wait(settings.heartbeat_s):
        if bus.taken_over.is_set():
            print(f"{settings_cls.service}: another connection logs in with account {bus.account} and takes "
                  "this one off the broker: is the service running twice? Stopping.", file=sys.stderr)
            service.stop()
            bus.close(publish_offline=False)
            return 3
        if bus.connected:
            bus.publish(topics.HEARTBEAT, Heartbeat(service=settings_cls.service,
                                                    uptime_s=time.monotonic() - started,
                                                    handled=bus.handled, errors=bus.errors))
    done = finished is not None and not signalled
    if done:
        log.info("%s: its work is done, stopping", settings_cls.service)
        bus.wait_connected(10.0)  # what it published while connecting is queued: sent, then the offline status
    service.stop()
    bus.close(detail="finished: its work is done" if done else "stopped")
    return 0
