"""The robot bridge behind its commands (a busy machine, a slow controller link): it keeps its state coming
and goes for a stream's newest target. The bridge runs in this process on the real broker, its robot a
backend that takes a fixed time per call and remembers what it was told: the scheduling is under test here,
not a robot (tests/test_robot_bridge.py runs the bridge against the simulated UR10)."""

from __future__ import annotations

import threading
import time

import pytest

from services.robot_bridge.backend import BackendState
from services.robot_bridge.config import RobotBridgeSettings
from services.robot_bridge.handlers import RobotBridge
from shared import topics
from shared.bus import Bus
from shared.messages import RobotOutcome, RobotResult, RobotState, SafetyState
from shared.robot_client import RobotClient
from testbed.harness import bus_settings

START = (0.5, 0.1, 0.4, 0.0, 3.14, 0.0)


class SlowRobot:
    """Every call takes `call_s` (a link slower than the stream); servo targets are kept with their time and
    reached at once."""

    name = "slow"

    def __init__(self, call_s: float):
        self.call_s, self.pose = call_s, START
        self.servoed: list[tuple[float, tuple]] = []
        self.lock = threading.Lock()

    def connect(self) -> None:
        pass

    def close(self) -> None:
        pass

    def state(self) -> BackendState:
        return BackendState(True, SafetyState.normal, True, (0.0,) * 6, self.pose, (0.0,) * 6, 1.0)

    def servo(self, pose, period_s, lookahead_s, gain) -> None:
        time.sleep(self.call_s)
        with self.lock:  # and is there at once
            self.servoed.append((time.time(), tuple(pose)))
            self.pose = tuple(pose)

    def stop(self, deceleration: float) -> None:
        pass

    def progress(self):
        return None


@pytest.fixture
def slow_bridge(broker, client, tmp_path):
    def start(call_s: float, command_max_age_s: float | None = None):
        bus_config = bus_settings(broker.files)
        if command_max_age_s is not None:
            bus_config = bus_config.model_copy(update={"command_max_age_s": command_max_age_s})
        settings = RobotBridgeSettings(bus=bus_config, estop_latch_dir=tmp_path)
        robot = SlowRobot(call_s)
        bus = Bus(settings.bus, "cell1", "robot_bridge", persistent=False)
        bridge = RobotBridge(settings, bus, robot)
        bus.start(wait_s=10)
        bridge.start()
        started.append((bridge, bus))
        rec = client().watch(topics.ROBOT_STATE, "robot_bridge").watch(topics.ROBOT_RESULT, "robot_bridge").start()
        rec.wait_for(RobotState, lambda s: s.connected)
        return robot, rec, RobotClient(rec.bus)

    started: list = []
    yield start
    for bridge, bus in started:
        bridge.stop()
        bus.close(publish_offline=False)


def target(i: int) -> dict:
    """0.15 mm a period (19 mm/s): the 100th is 15 mm from the start, within the bridge's 20 mm jump limit
    however many of those before it were skipped."""
    return {"kind": "servo", "pose": [START[0], START[1] + 0.00015 * i, *START[2:]], "period_s": 0.008}


def test_a_stream_the_robot_cannot_keep_up_with_is_followed_to_its_newest_target(slow_bridge):
    """100 targets of one stream at once to a robot taking 20 ms a call: the bridge sends the newest queued
    target, not each of them 20 ms after the one before (2 s behind the stream by its end). The speed check
    counts the periods the skipped targets spanned: 0.15 mm a period is no jump."""
    robot, rec, client = slow_bridge(call_s=0.02)
    stream = None
    for i in range(1, 101):
        stream = client.stream(stream, target(i))
    last = tuple(target(100)["pose"])

    def refused():
        return [r for r in rec.of(RobotResult) if r.outcome is RobotOutcome.refused]

    rec.wait_for(RobotState, lambda s: refused() or (robot.servoed and robot.servoed[-1][1] == last), timeout_s=30)
    assert not refused(), refused()[0].detail
    assert len(robot.servoed) < 50, f"{len(robot.servoed)} of 100 targets sent one after another"
    ys = [pose[1] for _, pose in robot.servoed]
    assert ys == sorted(ys), "in the stream's order"


def test_a_backlog_of_commands_keeps_the_state_coming(slow_bridge):
    """60 servo commands of their own (nothing replaces another) to a robot taking 25 ms a call: 1.5 s of
    work queued at once. The state (25 Hz) goes on being published meanwhile, not only once the queue is
    empty: a client judging where the robot is (teleoperation's lead) would otherwise look seconds back."""
    robot, rec, client = slow_bridge(call_s=0.025)
    for i in range(1, 61):
        client.send(target(i))
    rec.wait_for(RobotState, lambda s: len(robot.servoed) == 60, timeout_s=30)
    first, last = robot.servoed[0][0], robot.servoed[-1][0]
    during = [s for s in rec.of(RobotState) if first < s.header.stamp < last]
    assert len(during) >= 5, f"{len(during)} states in the {last - first:.2f} s the bridge worked through its queue"


def test_a_command_that_waited_in_the_backlog_past_its_age_is_refused_and_never_sent(slow_bridge):
    """60 servo commands of their own at once to a robot taking 25 ms a call, bus.command_max_age_s 0.5 s:
    those the bridge reaches more than 0.5 s after they were given are refused ("give it again"), and none of
    them reaches the robot: fresh when they came, they were no longer given now."""
    robot, rec, client = slow_bridge(call_s=0.025, command_max_age_s=0.5)
    sent = {client.send(target(i)).command_id: tuple(target(i)["pose"]) for i in range(1, 61)}

    def refused():
        return {r.command_id: r for r in rec.of(RobotResult) if r.outcome is RobotOutcome.refused}

    rec.wait_for(RobotState, lambda s: len(refused()) + len(robot.servoed) >= 60, timeout_s=30)  # each one or other
    late = refused()
    assert late, f"all {len(robot.servoed)} sent to the robot, the last ~1.5 s after it was given"
    assert all("give it again" in r.detail for r in late.values()), [r.detail for r in late.values()]
    reached = {pose for _, pose in robot.servoed}
    assert not any(sent[i] in reached for i in late), "a refused command reached the robot"
