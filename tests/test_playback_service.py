"""The playback service with the FSM, the robot bridge and the simulated UR10: parameters by voice and GUI,
robot code on a dry run, play to the end, stop at once, and refusals with their reasons."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from services.sim_robot.urscript import parse
from shared import topics
from shared.intent_client import IntentClient
from shared.messages import FsmState, PlaybackParametersSet, PlaybackProgress, RobotState
from shared.program import Program, TaughtPoint, TaughtSpline
from shared.program_store import ProgramStore
from testbed.harness import ServiceProcess, bus_settings
from tests.robot_support import start_sim

# on a slow machine beside other work, starting four services took 100 s in one run, and the simulated
# controller (its own clock) 47 s of wall time to reach the first waypoint in another: the waits allow it
pytestmark = pytest.mark.timeout(300)


def edges() -> Program:
    line = [(x, -0.12, 0.012) for x in np.linspace(-0.06, 0.06, 7)]
    return Program(name="edges", objects=[
        TaughtPoint(p_target=(-0.06, -0.15, 0.012), frames=10, spread_mm=0.2),
        TaughtSpline(raw=line, waypoints=[line[0], line[3], line[6]], tolerance_mm=0.5)])


@pytest.fixture
def cell(broker, fsm, start_service, client, tmp_path):
    db, calibration = tmp_path / "programs.db", tmp_path / "robot_calibration.yaml"
    ProgramStore(db).save(edges())
    calibration.write_text("X_base_target: {xyz: [0.62, -0.30, 0.0], rvec: [0.0, 0.0, 1.5707963]}\n")
    sim, host = start_sim(broker.files)
    procs = [sim, ServiceProcess("robot_bridge", broker.files, env={"NOCODE_UR__HOST": host}).start()]
    procs[1].wait_online()
    start_service("playback", env={"NOCODE_DATABASE": str(db), "NOCODE_CALIBRATION": str(calibration),
                                   "NOCODE_CODE_DIR": str(tmp_path / "code")})
    rec = client().watch(topics.PLAYBACK_PROGRESS, "playback").watch(topics.FSM_STATE, "fsm") \
        .watch(topics.ROBOT_STATE, "robot_bridge").start()
    rec.wait_for(RobotState, lambda s: s.connected and s.program_running, timeout_s=60)
    with IntentClient(bus_settings(broker.files), "cell1") as keyboard:
        yield keyboard, rec, calibration
    for p in reversed(procs):
        p.stop()


def progress(rec, predicate, timeout_s=10.0) -> PlaybackProgress:
    return rec.wait_for(PlaybackProgress, predicate, timeout_s)


def test_parameters_by_voice_and_gui_and_out_of_range_refused(cell):
    keyboard, rec, _ = cell
    keyboard.say("playback mode")
    progress(rec, lambda p: p.program == "edges" and p.command == "load")
    keyboard.say("set speed 50")
    assert progress(rec, lambda p: p.command == "set_speed").speed_mps == pytest.approx(0.125)
    keyboard.say("set blend 8")
    assert progress(rec, lambda p: p.command == "set_blend").blend_m == pytest.approx(0.008)
    rec.bus.publish(topics.PLAYBACK_PARAMETERS, PlaybackParametersSet(speed_mps=2.0)).wait(5)
    refused = progress(rec, lambda p: not p.ok and "refused" in p.feedback)
    assert "allowed up to 0.25" in refused.feedback and refused.speed_mps == pytest.approx(0.125)
    rec.bus.publish(topics.PLAYBACK_PARAMETERS, PlaybackParametersSet(speed_mps=0.05, motion="process")).wait(5)
    assert progress(rec, lambda p: p.speed_mps == pytest.approx(0.05)).motion == "process"


def test_dry_run_writes_the_robot_code_without_moving(cell):
    keyboard, rec, _ = cell
    keyboard.say("playback mode")
    start = rec.wait_for(RobotState).tcp_pose
    keyboard.say("dry run")
    done = progress(rec, lambda p: p.command == "dry_run" and p.ok)
    folder = Path(done.code_dir)
    assert sorted(p.suffix for p in folder.iterdir()) == [".csv", ".json", ".mod", ".script", ".src"]
    assert len(parse((folder / "nocode_edges.script").read_text()).statements) == done.waypoints + 1
    assert done.waypoints == len(done.path_base) == 8  # approach, point, 2 lifts, 3 spline, retract
    time.sleep(0.3)
    rec.clear()
    assert np.allclose(rec.wait_for(RobotState).tcp_pose, start, atol=1e-9)


def test_play_runs_to_the_end_and_the_fsm_returns_to_ready(cell):
    keyboard, rec, _ = cell
    keyboard.say("playback mode")
    keyboard.say("play")
    progress(rec, lambda p: p.sub_state == "playing")
    done = progress(rec, lambda p: p.command == "play" and p.ok and p.feedback.endswith("played"), timeout_s=240)
    rec.wait_for(FsmState, lambda s: s.mode == "playback" and s.sub_state == "ready")
    seen = {p.waypoint for p in rec.of(PlaybackProgress) if p.waypoint is not None}
    assert len(seen) >= 4
    rec.clear()
    tcp = rec.wait_for(RobotState).tcp_pose
    assert 1000 * np.linalg.norm(np.subtract(tcp[:3], done.path_base[-1])) < 0.5


def test_stop_halts_the_robot_at_once(cell):
    keyboard, rec, _ = cell
    keyboard.say("playback mode")
    keyboard.say("set speed 20")
    keyboard.say("play")
    progress(rec, lambda p: p.waypoint is not None and p.waypoint >= 1, timeout_s=120)
    keyboard.say("stop")
    progress(rec, lambda p: p.command == "stop" and "stopped" in p.feedback)
    rec.wait_for(FsmState, lambda s: s.sub_state == "ready")
    time.sleep(0.3)
    rec.clear()
    assert np.linalg.norm(rec.wait_for(RobotState).tcp_speed[:3]) < 1e-6


def test_the_robot_stops_when_the_fsm_dies_during_play(cell, fsm):
    keyboard, rec, _ = cell
    keyboard.say("playback mode")
    keyboard.say("set speed 20")
    keyboard.say("play")
    progress(rec, lambda p: p.waypoint is not None and p.waypoint >= 1, timeout_s=120)
    fsm.process.kill()  # no goodbye: the broker publishes its last will
    progress(rec, lambda p: "main controller went offline" in p.feedback)
    rec.clear()
    rec.wait_for(RobotState, lambda s: np.linalg.norm(s.tcp_speed[:3]) < 1e-6 and not s.moving, timeout_s=5)


def test_play_without_a_robot_calibration_is_refused_with_the_way_out(cell):
    keyboard, rec, calibration = cell
    calibration.unlink()
    keyboard.say("playback mode")
    keyboard.say("play")
    refused = progress(rec, lambda p: p.command == "play" and not p.ok)
    assert "run the robot calibration" in refused.feedback
    rec.wait_for(FsmState, lambda s: s.mode == "playback" and s.sub_state == "ready")
