"""Fixtures: a real Mosquitto with the project's broker/ config on free ports, service processes, and a
recorder that collects what crosses the bus."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import pytest

from shared import topics
from shared.bus import Bus
from shared.messages import Message
from testbed.harness import LocalBroker, ServiceProcess, bus_settings


@pytest.fixture
def broker(tmp_path):
    with LocalBroker.on_free_ports(tmp_path / "broker") as b:
        yield b


@pytest.fixture
def start_service(broker):
    started: list[ServiceProcess] = []

    def start(name: str, cell: str = "cell1", env: dict[str, str] | None = None) -> ServiceProcess:
        proc = ServiceProcess(name, broker.files, cell=cell, env=env).start()
        started.append(proc)
        proc.wait_online()
        return proc

    yield start
    for proc in started:
        proc.stop()


@pytest.fixture
def fsm(start_service):
    return start_service("fsm")


class Recorder:
    """A client on the bus (as some service account) that keeps every message of the channels it watches."""

    def __init__(self, bus: Bus):
        self.bus = bus
        self.messages: list[tuple[str, Message]] = []
        self._cond = threading.Condition()

    def watch(self, channel: topics.Channel, publisher: str = topics.ANY) -> Recorder:
        self.bus.subscribe(channel, self._keep, publisher=publisher)
        return self

    def start(self) -> Recorder:
        self.bus.start(wait_s=10)
        return self

    def _keep(self, msg: Message, topic: str) -> None:
        with self._cond:
            self.messages.append((topic, msg))
            self._cond.notify_all()

    def of(self, model: type[Message]) -> list[Message]:
        with self._cond:
            return [m for _, m in self.messages if isinstance(m, model)]

    def wait_for(self, model: type[Message], predicate: Callable[[Message], bool] = lambda m: True,
                 timeout_s: float = 10.0) -> Message:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                for _, m in self.messages:
                    if isinstance(m, model) and predicate(m):
                        return m
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    seen = [f"{t}: {m.model_dump_json()[:160]}" for t, m in self.messages[-10:]]
                    raise AssertionError(f"no matching {model.__name__} within {timeout_s} s; last seen:\n"
                                         + "\n".join(seen))
                self._cond.wait(remaining)

    def wait_count(self, model: type[Message], count: int, timeout_s: float = 10.0) -> list[Message]:
        """At least `count` messages of `model`: what a publisher sent may still be on its way after it returns."""
        with self._cond:
            self._cond.wait_for(lambda: len(self.of(model)) >= count, timeout_s)
            kept = self.of(model)
        assert len(kept) >= count, f"{len(kept)} of the {count} {model.__name__} sent arrived within {timeout_s} s"
        return kept

    def clear(self) -> None:
        with self._cond:
            self.messages.clear()


@pytest.fixture
def client(broker):
    """A connected bus client with the keyboard's account (cli), plus a recorder on it."""
    made: list[Bus] = []

    def make(cell: str = "cell1", account: str = "cli", **settings) -> Recorder:
        bus = Bus(bus_settings(broker.files, **settings), cell, account, persistent=False)
        made.append(bus)
        return Recorder(bus)

    yield make
    for bus in made:
        bus.close(publish_offline=False)


# Files whose tests run a camera pipeline, a speech model or a whole cell: each takes most of a core or
# more. Under pytest-xdist (make test: -n 2 --dist loadgroup) they run one after another on one worker,
# while the other worker runs the light tests beside them; never two heavy ones at once on two cores.
HEAVY = {"test_gui", "test_teleop", "test_e2e", "test_handeye", "test_vision_pipeline", "test_vision_service",
         "test_vision_teleop", "test_vision_recording", "test_camera_speedups", "test_voice_service",
         "test_voice_german", "test_voice_pauses", "test_published_messages"}


def pytest_collection_modifyitems(items):
    for item in items:
        if item.path.stem in HEAVY:
            item.add_marker(pytest.mark.xdist_group("heavy"))
