"""The robot bridge's contract over MQTT, run against every backend (today: ur_rtde driving the simulated
UR10 over its real protocols). What a client sees: state at a steady rate, results of each command,
refusals before anything moves, the watchdog, the emergency stop, and a lost controller."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from shared import topics
from shared.messages import (
    Availability,
    EmergencyStop,
    ErrorReport,
    RobotOutcome,
    RobotResult,
    RobotState,
    SafetyState,
    ServiceStatus,
)
from shared.robot_client import RobotClient, RobotFuture
from testbed.harness import ServiceProcess
from tests.robot_support import start_sim

BACKENDS = ["ur_rtde"]  # a new backend: add its name, and what it needs to start below


@pytest.fixture(params=BACKENDS)
def robot(request, broker, client):
    sim, host = start_sim(broker.files)
    bridge = ServiceProcess("robot_bridge", broker.files, env={
        "NOCODE_BACKEND": request.param, "NOCODE_UR__HOST": host, "NOCODE_RECONNECT_S": "0.5"}).start()
    bridge.wait_online()
    rec = client().watch(topics.ROBOT_STATE, "robot_bridge").watch(topics.ROBOT_RESULT, "robot_bridge") \
        .watch(topics.ERROR, "robot_bridge").start()
    rec.wait_for(RobotState, lambda s: s.connected and s.program_running, timeout_s=20)
    robot = Robot(rec, broker.files, host, sim, bridge)
    yield robot
    robot.bridge.stop()
    robot.sim.stop()  # a test may have started another


class Robot:
    """Commands through the project's robot client; the recorder sees everything the bridge says."""

    def __init__(self, rec, files, host, sim, bridge):
        self.rec, self.files, self.host, self.sim, self.bridge = rec, files, host, sim, bridge
        self.client = RobotClient(rec.bus)

    def restart_bridge(self) -> None:
        self.bridge.stop()
        self.bridge = ServiceProcess("robot_bridge", self.files, env=self.bridge.env).start()
        self.bridge.wait_online()

    def send(self, action: dict) -> RobotFuture:
        return self.client.send(action)

    def result(self, sent: RobotFuture, *outcomes: RobotOutcome, timeout_s: float = 10.0) -> RobotResult:
        """The first answer with one of `outcomes`; a final one through the client's future."""
        if all(o.is_final for o in outcomes):
            result = sent.result(timeout_s)
            assert result.outcome in outcomes, result
            return result
        return self.rec.wait_for(RobotResult, lambda r: r.command_id == sent.command_id and r.outcome in outcomes,
                                 timeout_s=timeout_s)

    def state(self, predicate=lambda s: True, timeout_s: float = 5.0) -> RobotState:
        self.rec.clear()
        return self.rec.wait_for(RobotState, lambda s: s.connected and predicate(s), timeout_s=timeout_s)


def shifted(pose, dx=0.0, dy=0.0, dz=0.0):
    return [pose[0] + dx, pose[1] + dy, pose[2] + dz, *pose[3:]]


def test_state_is_published_at_a_steady_rate(robot):
    robot.rec.clear()
    time.sleep(1.0)
    states = robot.rec.of(RobotState)
    assert 15 <= len(states) <= 35  # 25 Hz configured
    s = states[-1]
    assert s.backend == "ur_rtde" and s.safety is SafetyState.normal
    assert np.allclose(s.q, [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0], atol=1e-6)


def test_blended_path_reports_progress_and_ends_on_the_last_waypoint(robot):
    start = robot.state().tcp_pose
    waypoints = [shifted(start, 0.05), shifted(start, 0.05, 0.05), shifted(start, 0.0, 0.05)]
    cid = robot.send({"kind": "move_path", "speed_mps": 0.2, "acceleration_mps2": 1.0, "waypoints": [
        {"pose": waypoints[0], "blend_m": 0.01}, {"pose": waypoints[1], "blend_m": 0.01}, {"pose": waypoints[2]}]})
    robot.result(cid, RobotOutcome.accepted)
    robot.result(cid, RobotOutcome.done)
    seen = {r.waypoint for r in robot.rec.of(RobotResult) if r.command_id == cid.command_id and r.outcome == "progress"}
    assert {1, 2} <= seen
    end = robot.state(lambda s: not s.moving).tcp_pose
    assert 1000 * np.linalg.norm(np.subtract(end[:3], waypoints[2][:3])) < 0.1


def test_commands_outside_the_limits_are_refused_before_anything_moves(robot):
    start = robot.state().tcp_pose
    outside = robot.send({"kind": "move_to", "pose": shifted(start, dz=-start[2] - 0.05), "speed_mps": 0.1,
                          "acceleration_mps2": 1.0})
    assert "workspace box" in robot.result(outside, RobotOutcome.refused).detail
    fast = robot.send({"kind": "move_to", "pose": shifted(start, dz=-0.05), "speed_mps": 2.0,
                       "acceleration_mps2": 1.0})
    assert "above the limit" in robot.result(fast, RobotOutcome.refused).detail
    jump = robot.send({"kind": "servo", "pose": shifted(start, dx=0.1)})
    assert "jumped" in robot.result(jump, RobotOutcome.refused).detail
    assert np.allclose(robot.state().tcp_pose, start, atol=1e-9)


def test_a_servo_stream_is_judged_against_the_tcp_now_not_the_last_published_state(robot, broker):
    """With states published once a second, a stream at 5 cm/s runs 20 mm (the jump limit) ahead of the
    last published TCP within 0.4 s; the robot itself follows it within a few mm."""
    robot.bridge.stop()
    robot.bridge = ServiceProcess("robot_bridge", broker.files, env={
        **robot.bridge.env, "NOCODE_STATE_RATE_HZ": "1"}).start()
    robot.bridge.wait_online()
    start = robot.state(timeout_s=10).tcp_pose
    sent = []
    for i in range(1, 101):  # 40 mm in 0.8 s, a target every 8 ms as the teleop stream sends them
        sent.append(robot.send({"kind": "servo", "pose": shifted(start, dy=0.0004 * i), "period_s": 0.008}))
        time.sleep(0.008)
    # followed to the stream's end before it is stopped: on a busy machine the bridge may run behind it
    end = robot.rec.wait_for(RobotState, lambda s: s.connected and s.tcp_pose[1] - start[1] > 0.039 and not s.moving,
                             timeout_s=10).tcp_pose  # not robot.state(): that forgets the results kept so far
    robot.send({"kind": "stop"})
    ids = {f.command_id for f in sent}
    refused = [r for r in robot.rec.of(RobotResult) if r.command_id in ids and r.outcome is RobotOutcome.refused]
    assert not refused, refused[0].detail
    assert end[1] - start[1] < 0.041, "the robot followed the stream to its last target"


def test_malformed_command_is_answered_on_the_error_topic(robot):
    robot.rec.bus.publish_raw(topics.ROBOT_COMMAND.topic("cell1", "cli"), json.dumps(
        {"command_id": "bad", "action": {"kind": "move_to", "pose": [0, 0, 0, 0, 0, 0], "speed_mps": -1,
                                         "acceleration_mps2": 1}}).encode()).wait_for_publish(5)
    error = robot.rec.wait_for(ErrorReport)
    assert "speed_mps" in error.reason


def test_a_servo_stream_that_goes_quiet_is_stopped_by_the_watchdog(robot):
    start = robot.state().tcp_pose
    for i in range(1, 26):
        robot.send({"kind": "servo", "pose": shifted(start, dy=0.0008 * i), "period_s": 0.02})
        time.sleep(0.02)
    stopped = robot.rec.wait_for(RobotResult, lambda r: r.command_id == "watchdog", timeout_s=3)
    assert stopped.outcome is RobotOutcome.stopped and stopped.kind == "servo"
    # the servo's last approach may still be settling (µm/s) when the bridge first says "not moving"
    state = robot.state(lambda s: not s.moving and np.linalg.norm(s.tcp_speed[:3]) < 1e-6)
    assert 0.015 < state.tcp_pose[1] - start[1] < 0.021


def test_a_jog_that_goes_quiet_is_stopped_by_the_watchdog(robot):
    robot.send({"kind": "jog", "twist": [0.05, 0, 0, 0, 0, 0], "acceleration_mps2": 0.5})
    stopped = robot.rec.wait_for(RobotResult, lambda r: r.command_id == "watchdog", timeout_s=3)
    assert stopped.kind == "jog"
    time.sleep(0.3)
    assert np.linalg.norm(robot.state().tcp_speed[:3]) < 1e-6


def test_emergency_stop_halts_a_move_and_blocks_motion_until_reset(robot):
    start = robot.state().tcp_pose
    cid = robot.send({"kind": "move_to", "pose": shifted(start, dz=-0.3), "speed_mps": 0.2,
                      "acceleration_mps2": 1.0})
    robot.result(cid, RobotOutcome.accepted)
    robot.state(lambda s: start[2] - s.tcp_pose[2] > 0.01)  # under way (a busy machine: not after a fixed time)
    robot.rec.bus.publish(topics.ESTOP, EmergencyStop(reason="test button")).wait(5)
    assert "test button" in robot.result(cid, RobotOutcome.stopped).detail
    state = robot.state(lambda s: s.safety is SafetyState.protective_stop)
    assert 0.01 < start[2] - state.tcp_pose[2] < 0.25
    again = robot.send({"kind": "move_to", "pose": start, "speed_mps": 0.2, "acceleration_mps2": 1.0})
    assert "reset_stop" in robot.result(again, RobotOutcome.refused).detail
    reset = robot.send({"kind": "reset_stop"})
    assert robot.result(reset, RobotOutcome.done).detail == "protective stop released"
    back = robot.send({"kind": "move_to", "pose": start, "speed_mps": 0.2, "acceleration_mps2": 1.0})
    robot.result(back, RobotOutcome.done)


def test_a_move_stops_when_the_fsm_goes_offline(robot, client):
    fsm = client(account="fsm").start()  # the FSM's status as the broker keeps it: online, then its last will
    fsm.bus.publish(topics.STATUS, ServiceStatus(service="fsm", availability=Availability.online)).wait(5)
    start = robot.state().tcp_pose
    cid = robot.send({"kind": "move_to", "pose": shifted(start, dz=-0.3), "speed_mps": 0.1,
                      "acceleration_mps2": 1.0})
    robot.result(cid, RobotOutcome.accepted)
    fsm.bus.publish(topics.STATUS, ServiceStatus(service="fsm", availability=Availability.offline,
                                                 detail="connection lost")).wait(5)
    assert "main controller (fsm) went offline" in robot.result(cid, RobotOutcome.stopped).detail
    robot.state(lambda s: not s.moving and np.linalg.norm(s.tcp_speed[:3]) < 1e-6)


def test_an_emergency_stop_survives_a_restart_of_the_bridge(robot):
    robot.rec.bus.publish(topics.ESTOP, EmergencyStop(reason="test button")).wait(5)
    robot.state(lambda s: s.safety is SafetyState.protective_stop)
    robot.restart_bridge()
    state = robot.state(lambda s: "test button" in s.detail, timeout_s=20)
    assert "before the bridge restarted" in state.detail
    start = state.tcp_pose
    moved = robot.send({"kind": "move_to", "pose": shifted(start, dz=-0.05), "speed_mps": 0.2,
                        "acceleration_mps2": 1.0})
    assert "test button" in robot.result(moved, RobotOutcome.refused).detail
    reset = robot.send({"kind": "reset_stop"})
    robot.result(reset, RobotOutcome.done)
    robot.restart_bridge()  # released: a restart no longer stops anything
    back = robot.send({"kind": "move_to", "pose": shifted(start, dz=-0.05), "speed_mps": 0.2,
                       "acceleration_mps2": 1.0})
    robot.result(back, RobotOutcome.done, timeout_s=20)


def test_an_unreachable_pose_is_a_failure_with_the_robot_protectively_stopped(robot):
    cid = robot.send({"kind": "move_to", "pose": [1.15, 1.15, 0.2, 3.14159, 0, 0], "speed_mps": 0.2,
                      "acceleration_mps2": 1.0})
    result = robot.result(cid, RobotOutcome.failed, RobotOutcome.done)
    assert result.outcome is RobotOutcome.failed
    robot.state(lambda s: s.safety is SafetyState.protective_stop)
    reset = robot.send({"kind": "reset_stop"})
    robot.result(reset, RobotOutcome.done)
    robot.state(lambda s: s.safety is SafetyState.normal and s.program_running)


def test_a_lost_controller_is_reported_and_reconnected(robot, broker):
    robot.sim.stop()
    offline = robot.rec.wait_for(RobotState, lambda s: not s.connected, timeout_s=10)
    assert robot.host in offline.detail
    sim = ServiceProcess("sim_robot", broker.files, env={"NOCODE_HOST": robot.host}).start()
    try:
        sim.wait_online()
        robot.rec.clear()
        robot.rec.wait_for(RobotState, lambda s: s.connected and s.program_running, timeout_s=20)
    finally:
        sim.stop()


def test_a_command_given_while_the_controller_is_away_is_refused_at_once_and_not_run_when_it_is_back(robot):
    """Sent while the controller is away, a move is answered then (not kept for a controller that may be back
    in a second or an hour): refused, with why and 'give it again'; the controller back, the TCP has not
    moved. (A command that waited in the bridge's own backlog: tests/test_robot_bridge_queue.py.)"""
    start = robot.state(timeout_s=10).tcp_pose
    robot.sim.stop()
    robot.rec.wait_for(RobotState, lambda s: not s.connected, timeout_s=10)
    move = robot.send({"kind": "move_to", "pose": shifted(start, dz=-0.05), "speed_mps": 0.1,
                       "acceleration_mps2": 1.0})
    result = robot.result(move, RobotOutcome.refused, RobotOutcome.accepted, timeout_s=30)
    assert result.outcome is RobotOutcome.refused, result
    assert "no robot connected" in result.detail and "give it again" in result.detail, result.detail
    robot.sim = ServiceProcess("sim_robot", robot.files, env={"NOCODE_HOST": robot.host}).start()
    robot.sim.wait_online()
    assert np.allclose(robot.state(lambda s: s.program_running, timeout_s=20).tcp_pose, start, atol=1e-6)


def test_a_joint_jog_turns_one_joint_and_stops_when_the_stream_goes_quiet(robot):
    too_fast = robot.send({"kind": "jog_joint", "speeds": [0, 0, 0, 0, 0, 2.0]})
    assert "joint speed" in robot.result(too_fast, RobotOutcome.refused).detail
    q0 = robot.state().q
    robot.send({"kind": "jog_joint", "speeds": [0, 0, 0, 0, 0, 0.3], "acceleration_rads2": 2.0})  # wrist 3
    stopped = robot.rec.wait_for(RobotResult, lambda r: r.command_id == "watchdog", timeout_s=3)
    assert stopped.kind == "jog_joint"
    q1 = robot.state(lambda s: not s.moving).q
    # how far it turned hangs on the controller keeping up with the wall clock the watchdog counts in
    assert 0.001 < q1[5] - q0[5] < 0.2, (q0, q1)
    assert np.max(np.abs(np.subtract(q1[:5], q0[:5]))) < 1e-6, "only that joint turned"
