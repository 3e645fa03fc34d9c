"""Teleoperation in the simulated cell: a generated recording of a palm moving along a known path plays through
the teleoperation camera service while a scripted operator says the commands at its frames; the robot's TCP,
the FSM, the teleop status and the robot commands are recorded, and the TCP is scored against
gain x the mapped true hand path.

Used by tests/test_teleop.py, `make bench-teleop` and `make demo`."""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from shared import poses, topics
from shared.bus import Bus
from shared.intent_client import IntentClient
from shared.messages import (
    CameraState,
    CameraStatus,
    FsmState,
    HandPosition,
    IntentResult,
    Outcome,
    RobotCommand,
    RobotState,
    TeleopStatus,
    TrackingState,
)
from shared.robot_client import RobotClient
from testbed.harness import ProcessCell, ServiceProcess
from testbed.loopback import free_controller_host
from testbed.vision import scenarios as S


def make_recording(path: Path, frames, hand: str | None = None, seed: int = 11) -> dict:
    """Render (once) a teleoperation recording of `frames`; returns its ground truth."""
    from testbed.vision.make_recording import DEFAULT_HAND, scene
    from testbed.vision.recordings import is_current, truth_path, write_synthetic

    path = Path(path)
    if not is_current(path):
        write_synthetic(path, scene(hand or DEFAULT_HAND, seed), frames)
    return json.loads(truth_path(path).read_text())


def square_recording(folder: Path, still_frames: int = 45, lock_frames: int = 40,
                     start_frames: int = 5) -> tuple[Path, dict]:
    path = Path(folder) / f"teleop_square_{start_frames}_{lock_frames}_{still_frames}_30fps.db3"
    return path, make_recording(path, S.teleop_square(still_frames=still_frames, lock_frames=lock_frames,
                                                      start_frames=start_frames))


def p_teleopcam_truth(truth: dict) -> dict[int, np.ndarray]:
    """frame number → the true hand point in the camera frame (the annotated fingertip: the palm moves with it)."""
    X = truth["X_target_color"]
    X_teleopcam_target = poses.inverse(poses.pose(X["translation"], X["rotvec"]))
    return {f["frame_number"]: poses.apply(X_teleopcam_target, f["p_target"])
            for f in truth["frames"] if f["p_target"] is not None}


@dataclass
class Session:
    """What happened while the recording played."""

    hands: list[tuple[float, HandPosition]] = field(default_factory=list)  # (monotonic receive time, palm)
    states: list[tuple[float, RobotState]] = field(default_factory=list)  # (monotonic receive time, state)
    fsm: list[FsmState] = field(default_factory=list)
    status: list[TeleopStatus] = field(default_factory=list)
    commands: list[tuple[float, RobotCommand]] = field(default_factory=list)  # (UNIX receive time, command)
    # (frame, phrase, answer, monotonic time the answer came)
    said: list[tuple[int, str, IntentResult, float]] = field(default_factory=list)
    locked_at: float | None = None  # monotonic receive time of the first status that says locked

    def frame_before(self, t: float) -> int:
        """The last frame whose palm message was received by monotonic time t."""
        return max(h.frame_number for r, h in self.hands if r <= t)

    def frame_times(self) -> dict[int, float]:
        """frame number → when its palm message was received (monotonic), to place robot states on frames."""
        return {h.frame_number: t for t, h in self.hands}

    def answered_at(self, phrase: str) -> float:
        """When (monotonic) the first answer to `phrase` came."""
        return next(t for _, p, _, t in self.said if p == phrase)

    def tcp(self) -> tuple[np.ndarray, np.ndarray]:
        t = np.array([s[0] for s in self.states])
        return t, np.array([s[1].tcp_pose for s in self.states])


class TeleopCell(ProcessCell):
    """broker, fsm, the simulated UR10, the robot bridge, teleop as processes; `session()` plays a recording
    through vision_teleop and says the script's phrases when its frames arrive."""

    SERVICES = ("fsm", "sim_robot", "robot_bridge", "teleop")

    def __init__(self, root: Path, teleop_env: dict[str, str] | None = None, echo=print):
        super().__init__(root)
        self.echo, self.teleop_env = echo, teleop_env or {}

    def __enter__(self) -> TeleopCell:
        host = free_controller_host()
        self.start(self.SERVICES, {"sim_robot": {"NOCODE_HOST": host},
                                   "robot_bridge": {"NOCODE_UR__HOST": host, "NOCODE_STATE_RATE_HZ": "50"},
                                   "teleop": self.teleop_env})
        self._wait_robot_connected()
        return self

    def _wait_robot_connected(self, timeout_s: float = 60.0) -> None:
        """Until the bridge says the robot is connected: the bridge is online before its ur_rtde client is
        (2 s later in a bench run), and a 'lock' before that is refused ('no robot connected')."""
        bus = Bus(self.bus_settings, "cell1", "cli", persistent=False)
        robot = RobotClient(bus)
        bus.start(wait_s=10)
        try:
            robot.wait_state(timeout_s)
        finally:
            bus.close(publish_offline=False)

    def restart_teleop(self, env: dict[str, str]) -> None:
        """Another configuration of the teleop service (e.g. the rate law)."""
        old = next(p for p in self.procs if p.name == "teleop")
        old.stop()
        self.procs.remove(old)
        proc = ServiceProcess("teleop", self.broker.files, env=env).start()
        proc.wait_online()
        self.procs.append(proc)

    def session(self, recording: Path, truth: dict, script: list[tuple[str, int, str]], timeout_s: float = 60.0,
                before: tuple[str, ...] = ("teleoperation mode",), on_start=None) -> Session:
        """script: (label, frames into that label, phrase), said when that frame's palm arrives; `before`: said
        once the camera service is online; on_start(): called once it shows a tracked palm (e.g. to start a
        voice)."""
        first = {}
        for f in truth["frames"]:
            first.setdefault(f["label"], f["frame_number"])
        pending = sorted((first[label] + offset, phrase) for label, offset, phrase in script)
        out = Session()
        done = threading.Event()
        bus = Bus(self.bus_settings, "cell1", "cli", persistent=False)

        bus.subscribe(topics.HAND, lambda m, _t: out.hands.append((time.monotonic(), m)), publisher="vision_teleop")
        bus.subscribe(topics.ROBOT_STATE, lambda m, _t: out.states.append((time.monotonic(), m)),
                      publisher="robot_bridge")
        bus.subscribe(topics.FSM_STATE, lambda m, _t: out.fsm.append(m), publisher="fsm")

        def on_status(status: TeleopStatus, _t) -> None:
            out.status.append(status)
            if status.locked and out.locked_at is None:
                out.locked_at = time.monotonic()

        bus.subscribe(topics.TELEOP_STATUS, on_status, publisher="teleop")
        bus.subscribe(topics.ROBOT_COMMAND, lambda m, _t: out.commands.append((time.time(), m)), publisher="teleop")
        streaming = threading.Event()

        def on_camera(status: CameraStatus, _t) -> None:  # the retained status may be the last session's "ended"
            if status.state is CameraState.streaming:
                streaming.set()
            elif status.state is CameraState.ended and streaming.is_set():
                done.set()

        bus.subscribe(topics.CAMERA, on_camera, publisher="vision_teleop")
        bus.start(wait_s=10)
        with IntentClient(self.bus_settings, "cell1", timeout_s=10) as keyboard:
            camera = ServiceProcess("vision_teleop", self.broker.files, env={
                "NOCODE_SOURCE__PATH": str(recording), "NOCODE_SOURCE__REAL_TIME": "true",
                "NOCODE_PREVIEW__RATE_HZ": "0"}).start()
            try:
                camera.wait_online()  # the FSM enters teleoperation only while its camera service is up
                for phrase in before:
                    self._say(keyboard, out, 0, phrase)
                deadline = time.monotonic() + timeout_s
                seen = 0
                while not done.is_set() and time.monotonic() < deadline:
                    time.sleep(0.005)
                    fresh = out.hands[seen:]
                    frame = max((h.frame_number for _, h in fresh), default=0)
                    seen += len(fresh)
                    if on_start is not None and any(h.tracking is TrackingState.tracked for _, h in fresh):
                        on_start()
                        on_start = None
                    while pending and frame >= pending[0][0]:
                        self._say(keyboard, out, frame, pending.pop(0)[1])
                time.sleep(0.5)
            finally:
                camera.stop()
                bus.close(publish_offline=False)
            keyboard.say("home")  # the next session starts from idle
        return out

    def _say(self, keyboard: IntentClient, out: Session, frame: int, phrase: str) -> None:
        result = keyboard.say(phrase)
        out.said.append((frame, phrase, result, time.monotonic()))
        ok = result.outcome is not Outcome.rejected
        self.echo(f"  > {phrase:<20} {'✓' if ok else '✗ ' + result.reason}")


def expected_tcp(session: Session, truth: dict, R_base_teleopcam, gain: float, lock_frame: int,
                 frames: list[int]) -> np.ndarray:
    """gain × the mapped true hand offsets from the lock frame, added to the TCP at lock."""
    p_true = p_teleopcam_truth(truth)
    tcp_lock = tcp_at(session, lock_frame)
    R = np.asarray(R_base_teleopcam, float)
    return np.array([tcp_lock + gain * (R @ (p_true[f] - p_true[lock_frame])) for f in frames])


def tcp_at(session: Session, frame: int) -> np.ndarray:
    """The TCP position reported nearest after the frame's palm message arrived."""
    t_frame = session.frame_times()[frame]
    t, tcp = session.tcp()
    return tcp[min(np.searchsorted(t, t_frame), len(t) - 1), :3]


def polyline_distance(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance of each point to the polyline through `line`."""
    a, b = line[:-1], line[1:]
    ab = b - a
    length2 = np.maximum(np.sum(ab * ab, axis=1), 1e-18)
    s = np.clip(np.einsum("kij,ij->ki", points[:, None, :] - a[None], ab) / length2, 0.0, 1.0)
    closest = a[None] + s[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None, :] - closest, axis=2), axis=1)
