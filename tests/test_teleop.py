"""Teleoperation with the real processes: a generated recording of a palm tracing a square in front of the
teleoperation camera plays through vision_teleop → teleop → robot bridge → the simulated UR10 (ur_rtde),
while the keyboard (or the voice service) says the commands at its frames."""

from __future__ import annotations

import numpy as np
import pytest

from services.teleop.config import TeleopSettings
from shared import poses
from shared.commands import Command, Mode
from shared.config import REPO_ROOT
from testbed.teleop import TeleopCell, expected_tcp, polyline_distance, square_recording
from testbed.vision.synthetic import FixturesMissing

R = TeleopSettings().mapping.R_base_teleopcam


@pytest.fixture(scope="module")
def recordings():
    return REPO_ROOT / "build" / "recordings" / "teleop"  # generated once (fixed seed), like the task recordings


def square(recordings, start_frames=60, **kw):
    """The square, two seconds without a hand first: the teleoperation mode is entered meanwhile, however
    long that takes on a busy machine (a CI run took so long that 'lock', said at a frame number, came
    40 ms after the mode: every frame before it had gone by)."""
    try:
        return square_recording(recordings, start_frames=start_frames, **kw)
    except FixturesMissing as exc:
        pytest.skip(f"hand photographs not available: {exc}")


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    with TeleopCell(tmp_path_factory.mktemp("teleop-cell")) as cell:
        yield cell


def frames_labelled(truth, *labels) -> list[int]:
    return [f["frame_number"] for f in truth["frames"] if f["label"] in labels]


def between(session, first_frame: int, last_frame: int, after_s: float = 0.0) -> np.ndarray:
    """TCP poses reported while the palm messages of those frames arrived."""
    times = session.frame_times()
    t, tcp = session.tcp()
    t0 = times[min(f for f in times if f >= first_frame)]
    t1 = times[max(f for f in times if f <= last_frame)] + after_s
    return tcp[(t >= t0) & (t <= t1)]


def said_at(session, phrase: str) -> int:
    return next(frame for frame, p, *_ in session.said if p == phrase)


def test_the_hand_moves_the_robot_along_the_mapped_path_and_losing_it_stops_all(cell, recordings):
    recording, truth = square(recordings)
    s = cell.session(recording, truth, [("lock here", 20, "lock")])
    lock = said_at(s, "lock")
    t, tcp = s.tcp()
    before = tcp[(t >= s.answered_at("teleoperation mode")) & (t <= s.answered_at("lock"))]
    assert len(before) > 10 and np.ptp(before[:, :3], axis=0).max() < 1e-4, "nothing moves before 'lock'"
    path, held = frames_labelled(truth, "square"), frames_labelled(truth, "still")
    expected = expected_tcp(s, truth, R, TeleopSettings().position.gain, lock, [lock, *path])
    # to the end of the hand held still (1.5 s): a robot behind the hand (a busy machine) goes on along
    # the hand's path to where it was held
    executed = between(s, path[0], held[-1])[:, :3]
    d = polyline_distance(executed, expected)
    assert np.ptp(executed, axis=0).max() > 0.045, "the robot traced the 50 mm square"
    assert np.sqrt(np.mean(d ** 2)) < 0.005 and d.max() < 0.010, (np.sqrt(np.mean(d ** 2)), d.max())
    still = between(s, held[-10], held[-1])[:, :3]  # once it caught up: at rest, no drift
    assert np.linalg.norm(still[-1] - still[0]) < 0.001, "a still hand leaves the robot still"
    assert (s.fsm[-1].mode, s.fsm[-1].sub_state) == (Mode.teleoperation, "unlocked"), "hand gone: unlocked"
    assert s.status[-1].locked is False and "say 'lock hand' again" in s.status[-1].detail
    assert np.linalg.norm(s.states[-1][1].tcp_speed[:3]) < 0.001


def test_switch_turns_the_tool_instead_of_moving_it(cell, recordings):
    recording, truth = square(recordings)
    s = cell.session(recording, truth, [("lock here", 10, "lock"), ("lock here", 25, "switch")])
    assert any(f.sub_state == "rotating" for f in s.fsm)
    path = frames_labelled(truth, "square")
    during = between(s, path[0], path[-1], after_s=0.3)
    assert np.ptp(during[:, :3], axis=0).max() < 0.001, "the TCP stays where it is"
    start = poses.to_matrix(during[0])
    turns = [poses.difference(start, poses.to_matrix(p))[1] for p in during]
    assert max(turns) > 0.15, "it turns (rad)"


def test_an_axis_restriction_moves_only_that_axis(cell, recordings):
    recording, truth = square(recordings)
    # the square (camera x and y) maps to base y and z: with only y, z must not move
    s = cell.session(recording, truth, [("lock here", 5, "only y"), ("lock here", 20, "lock")])
    during = between(s, frames_labelled(truth, "square")[0], frames_labelled(truth, "still")[-1])[:, :3]
    assert np.ptp(during[:, 1]) > 0.045 and np.ptp(during[:, 0]) < 0.0005 and np.ptp(during[:, 2]) < 0.0005


def test_the_rate_law_drives_the_robot_like_a_joystick(cell, recordings):
    recording, truth = square(recordings)
    cell.restart_teleop({"NOCODE_LAW": "rate"})
    try:
        s = cell.session(recording, truth, [("lock here", 20, "lock")])
    finally:
        cell.restart_teleop({})
    lock = said_at(s, "lock")
    held = between(s, lock, frames_labelled(truth, "lock here")[-1])[:, :3]
    assert np.ptp(held, axis=0).max() < 0.0005, "a hand inside the box drives nothing"
    first_side = frames_labelled(truth, "square")[:30]  # to the user's left in the image: base −y
    moved = between(s, first_side[0], first_side[-1] + 15)[:, :3]
    # how far depends on how long the jog ran in the controller's time (5.7-8.7 mm with two processes
    # spinning, over 10 mm idle, 2.6 mm on a slow machine whose bridge refused some of its commands as
    # stale): the direction is the point, three times the 0.5 mm a still robot may show
    assert moved[-1][1] - moved[0][1] < -0.0015, "beyond the box the robot moves that way"
    assert (s.fsm[-1].mode, s.fsm[-1].sub_state) == (Mode.teleoperation, "unlocked")
    assert np.linalg.norm(s.states[-1][1].tcp_speed[:3]) < 0.001, "hand gone: the jog stopped"


@pytest.mark.timeout(300)  # on a fresh clone it renders its recording first (once; a minute on a busy machine)
def test_a_spoken_session_locks_and_moves_the_robot(cell, recordings, tmp_path):
    import os
    import threading

    from services.voice.audio import read_wav
    from testbed.harness import ServiceProcess
    from testbed.voice.dialog import Speaker
    from tests.voice_support import stream

    recording, truth = square(recordings, start_frames=5, lock_frames=390)
    speech = read_wav(stream(["teleoperation mode", "lock hand"], tmp_path, tmp_path / "teleop.wav", gap_s=1.0))
    microphone = tmp_path / "microphone"
    os.mkfifo(microphone)
    voice = ServiceProcess("voice", cell.broker.files, env={
        "NOCODE_AUDIO__KIND": "pipe", "NOCODE_AUDIO__PATH": str(microphone), "NOCODE_VAD__PUSH_TO_TALK": "false"})
    speaker = Speaker(microphone, None)  # silence at a microphone's pace, and the user's speech when said
    try:
        voice.start()
        speaker.start()
        # loaded before the hand is up: its start-up took so long beside two spinning processes that "lock
        # hand", played from a file as it started, came after the 13 s the hand is held up
        voice.wait_online(timeout_s=120)
        s = cell.session(recording, truth, [], before=(), timeout_s=90, on_start=lambda: threading.Thread(
            target=speaker.say, args=(speech,), daemon=True).start())  # said once the camera sees the hand
    finally:
        speaker.closing.set()
        voice.stop()
    assert any(f.sub_state == "translating" and f.last_command is Command.lock for f in s.fsm), voice.output()[-2000:]
    assert s.locked_at is not None, s.status[-1].detail
    # the lock takes the hand where it is when "lock hand" arrives; on a busy machine that may be in the
    # square already: the robot must follow the hand's motion from there on (to the end: it may lag)
    lock = s.frame_before(s.locked_at)
    path = [f for f in frames_labelled(truth, "square") if f > lock]
    assert len(path) > 60, f"locked at frame {lock}: too late to trace the square"
    expected = expected_tcp(s, truth, R, TeleopSettings().position.gain, lock, [lock, *path])
    moved = between(s, lock, max(s.frame_times()))[:, :3]
    assert np.ptp(moved, axis=0).max() > 0.9 * np.ptp(expected, axis=0).max() > 0.03, (
        f"the spoken lock drives the robot with the hand: locked at frame {lock}, moved "
        f"{np.ptp(moved, axis=0).round(4)} m, the hand {np.ptp(expected, axis=0).round(4)} m")


def test_joint_mode_turns_one_joint_alone(cell, recordings):
    recording, truth = square(recordings)
    s = cell.session(recording, truth, [("lock here", 10, "lock"), ("lock here", 20, "joint 6")])
    assert any(f.sub_state == "joint" for f in s.fsm)
    path = frames_labelled(truth, "square")
    times = s.frame_times()
    t0, t1 = times[min(f for f in times if f >= path[0])], times[max(f for f in times if f <= path[-1])]
    q = np.array([st.q for t, st in s.states if t0 <= t <= t1 + 0.3])
    assert np.ptp(q[:, 5]) > 0.02, "the hand to the side turns wrist 3"
    assert np.ptp(q[:, :5], axis=0).max() < 1e-6, "and nothing else"


def test_a_robot_slowed_down_is_waited_for_not_sent_a_target_that_ends_the_stream(cell, recordings):
    """The speed slider at 2 %: the robot closes on each servo target 50 times slower, and the hand runs more
    than 20 mm ahead of it (the bridge's jump limit), as it does of a simulator starved on a busy machine. The
    target stays within limits.max_lead_m of the TCP: the robot is waited for, and goes on following the hand
    until it is withdrawn."""
    from shared.bus import Bus
    from shared.robot_client import RobotClient

    bus = Bus(cell.bus_settings, "cell1", "cli", persistent=False)
    robot = RobotClient(bus)
    bus.start(wait_s=10)
    try:
        assert robot.send({"kind": "speed_fraction", "fraction": 0.02}).result(10).outcome.value == "done"
        recording, truth = square(recordings)
        s = cell.session(recording, truth, [("lock here", 20, "lock")])
    finally:
        robot.send({"kind": "speed_fraction", "fraction": 1.0}).result(10)
        bus.close(publish_offline=False)
    assert not any("ended the stream" in st.detail for st in s.status), [st.detail for st in s.status][-3:]
    moved = between(s, frames_labelled(truth, "square")[0], frames_labelled(truth, "still")[-1])[:, :3]
    assert np.ptp(moved, axis=0).max() > 0.008, "it followed, slowly"
    assert "say 'lock hand' again" in s.status[-1].detail and s.status[-1].locked is False
