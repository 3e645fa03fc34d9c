"""The whole loop, as a user runs it: a synthetic recording of a task plays through the vision service while
a scripted user speaks (types) the commands at the right frames; the program is saved, converted and
played on the simulated UR10; the TCP trajectory the simulator recorded (every control cycle) is compared
with the true path.

Used by `make bench-e2e`, `make demo` (task d) and tests/test_e2e.py."""

from __future__ import annotations

import json
import queue
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shared import poses, topics
from shared.bus import Bus
from shared.config import BusSettings
from shared.intent_client import IntentClient
from shared.messages import (
    CameraState,
    CameraStatus,
    FingertipPose,
    Outcome,
    PlaybackProgress,
    RobotState,
    TeachingProgress,
)
from testbed.harness import ProcessCell
from testbed.tasks import Task, recording


@dataclass
class TaskOutcome:
    task: str
    program: str
    max_mm: float
    mean_mm: float
    spline_waypoints: int
    executed: np.ndarray  # TCP positions during play, base frame
    taught_base: list[np.ndarray]  # taught points/splines in the base frame (from the program)
    truth_base: list[np.ndarray]
    log: list[str]


class ScriptedUser:
    """Says each phrase of the task when the vision service reaches its frame; then plays the program."""

    def __init__(self, bus_settings: BusSettings, cell: str, echo=print, tcp_trace: Path | None = None):
        """tcp_trace: the simulator's per-cycle TCP record (sim_robot's trace_path); the played path is read
        from it. Without it, from the robot states the bridge publishes, where a busy moment is a chord."""
        self.echo = echo
        self.tcp_trace = tcp_trace
        self.play_window = (0.0, 0.0)  # monotonic s
        self.intents = IntentClient(bus_settings, cell, timeout_s=10.0)
        self.bus = Bus(bus_settings, cell, "cli", persistent=False)
        self.events: queue.Queue = queue.Queue()
        self.states: list[tuple[float, RobotState]] = []
        self.recording_states = threading.Event()
        for channel, publisher in ((topics.FINGERTIP, "vision"), (topics.CAMERA, "vision"),
                                   (topics.TEACHING_PROGRESS, "teaching"), (topics.PLAYBACK_PROGRESS, "playback")):
            self.bus.subscribe(channel, lambda msg, _t: self.events.put(msg), publisher=publisher)
        self.bus.subscribe(topics.ROBOT_STATE, self._on_state, publisher="robot_bridge")

    def __enter__(self) -> ScriptedUser:
        self.intents.__enter__()
        self.bus.start(wait_s=10)
        return self

    def __exit__(self, *exc) -> None:
        self.bus.close(publish_offline=False)
        self.intents.__exit__(*exc)

    def _on_state(self, state: RobotState, _topic: str) -> None:
        if self.recording_states.is_set() and state.connected and state.tcp_pose:
            self.states.append((time.monotonic(), state))

    def executed_path(self, timeout_s: float = 10.0) -> np.ndarray:
        """TCP positions (base frame, m) during the last play."""
        if self.tcp_trace is None:
            return np.array([s.tcp_pose[:3] for _, s in self.states])
        return read_trace(self.tcp_trace, *self.play_window, timeout_s=timeout_s)

    def say(self, phrase: str, repeat_for_s: float = 0.0, at: float | None = None) -> bool:
        """Like a person: a refusal is heard, and the phrase said again (a moment later) until it is taken or
        repeat_for_s has passed (e.g. the FSM is still calibrating). at: UNIX time the words are said (the
        camera frame the script speaks at: this process may notice that frame late on a busy machine)."""
        give_up = time.monotonic() + repeat_for_s
        while True:
            result = self.intents.say(phrase, given_at=at)
            at = None  # a repeat is said now
            ok = result.outcome is not Outcome.rejected
            self.echo(f"  > {phrase:<16} {'✓' if ok else '✗ ' + result.reason}")
            if ok or time.monotonic() > give_up:
                return ok
            time.sleep(0.5)

    def teach(self, task: Task, timeout_s: float = 120.0, from_first_frame: bool = False) -> TeachingProgress | None:
        """Say each phrase when its frame arrives. from_first_frame: the camera loops its recording, so wait
        for it to start again before the first phrase. Ends when the recording ends (or wraps round)."""
        pending = sorted(task.say.items())
        last_progress, last_frame, started = None, 0, not from_first_frame
        stopped, cameras = "the time ran out", set()
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                msg = self.events.get(timeout=1.0)
            except queue.Empty:
                continue
            if isinstance(msg, TeachingProgress):
                last_progress = msg
                if msg.feedback and msg.command is not None:
                    self.echo(f"    teaching: {msg.feedback}")
            elif isinstance(msg, FingertipPose):
                wrapped = msg.frame_number < last_frame
                cameras.add(msg.camera)
                stopped = (f"frame {msg.frame_number} came after frame {last_frame} (cameras seen: "
                           f"{', '.join(sorted(cameras))})" if wrapped else f"frame {msg.frame_number} came")
                last_frame = msg.frame_number
                if not started:
                    started = wrapped or msg.frame_number <= 3
                    if not started:
                        continue
                elif wrapped or msg.frame_number >= len(task.frames) - 2:
                    break
                while pending and msg.frame_number >= pending[0][0]:
                    self.say(pending.pop(0)[1], repeat_for_s=5.0, at=msg.captured_at)
            elif isinstance(msg, CameraStatus) and msg.state is CameraState.ended:
                stopped = f"the camera reported the end of its recording after frame {last_frame}"
                break
        time.sleep(0.5)
        while not self.events.empty():
            msg = self.events.get()
            if isinstance(msg, TeachingProgress):
                last_progress = msg
        if pending:
            # why, for a run that fails here
            self.echo(f"  (recording ended before: {', '.join(p for _, p in pending)}: {stopped})")
        return last_progress

    def play(self, timeout_s: float = 180.0) -> PlaybackProgress | None:
        self.say("home")
        self.say("playback mode")
        self.states.clear()
        self.recording_states.set()
        started = time.monotonic()
        if not self.say("play"):
            return None
        deadline, playing, last = time.monotonic() + timeout_s, False, None
        while time.monotonic() < deadline:
            try:
                msg = self.events.get(timeout=1.0)
            except queue.Empty:
                continue
            if not isinstance(msg, PlaybackProgress):
                continue
            last = msg
            playing = playing or msg.sub_state == "playing"
            if playing and msg.sub_state == "ready":
                break
            if not msg.ok:
                break
        time.sleep(0.3)
        self.play_window = (started, time.monotonic())
        self.recording_states.clear()
        self.echo(f"    playback: {last.feedback if last else 'no answer'}")
        self.say("home")
        return last


def read_trace(path: Path, t0: float, t1: float, timeout_s: float = 10.0) -> np.ndarray:
    """TCP positions of the simulator's trace between monotonic times t0 and t1; waits (up to timeout_s)
    for the simulator to have written its rows past t1."""
    deadline = time.monotonic() + timeout_s
    while True:
        text = path.read_text(encoding="utf-8")
        complete = text[: text.rfind("\n") + 1].splitlines()[1:]  # the last row may be half-flushed
        rows = np.array([[float(v) for v in line.split(",")] for line in complete]).reshape(-1, 5)
        if (len(rows) and rows[-1, 1] >= t1) or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    if not len(rows) or rows[-1, 1] < t1:
        raise RuntimeError(f"the simulator's TCP trace {path} has no rows up to the end of the play")
    inside = (rows[:, 1] >= t0) & (rows[:, 1] <= t1)
    return rows[inside, 2:5]


# The bridge's limits rather than the handeye service's careful defaults: the cell is simulated, the views the same.
FAST_HANDEYE = {"NOCODE_PLAN__SPEED_MPS": "0.5", "NOCODE_PLAN__ACCELERATION_MPS2": "2.0"}

REACHED_M = 0.001  # the TCP at a waypoint: a move ends within 0.1 mm of it (robot.movel_error_mm)


def _polyline_distance(points: np.ndarray, line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance of each point to a polyline, and where along it (0..1 of its length) the closest point lies."""
    a, b = line[:-1], line[1:]
    ab = b - a
    seg_len = np.linalg.norm(ab, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    t = np.clip(np.einsum("psk,sk->ps", points[:, None, :] - a[None], ab) / np.maximum(seg_len ** 2, 1e-18), 0, 1)
    closest = a[None] + t[..., None] * ab[None]
    d = np.linalg.norm(points[:, None, :] - closest, axis=2)
    k = np.argmin(d, axis=1)
    along = (cum[k] + t[np.arange(len(points)), k] * seg_len[k]) / max(cum[-1], 1e-12)
    return d[np.arange(len(points)), k], along


def _densify(line: np.ndarray, step: float = 0.001) -> np.ndarray:
    out = [line[0]]
    for p, q in zip(line[:-1], line[1:]):
        n = max(int(np.ceil(np.linalg.norm(q - p) / step)), 1)
        out += [p + (q - p) * f for f in np.linspace(0, 1, n + 1)[1:]]
    return np.array(out)


def _playing_window(executed: np.ndarray, path: np.ndarray, start: int) -> tuple[int, int] | None:
    """The samples the robot plays `path` in, at or after `start`: to the first arrival at its last waypoint
    after leaving the first, from the last time at the first before that. When one spline ends where the next
    begins, the robot lifts, moves and comes down there again: that transfer belongs to neither path."""
    def near(p, after):
        return np.flatnonzero(np.linalg.norm(executed[after:] - p, axis=1) < REACHED_M) + after

    at_first = near(path[0], start)
    if not len(at_first):
        return None
    away = np.flatnonzero(np.linalg.norm(executed[at_first[0]:] - path[0], axis=1) >= REACHED_M)
    at_last = near(path[-1], at_first[0] + int(away[0])) if len(away) else []
    if not len(at_last):
        return None
    end = int(at_last[0])
    return int(at_first[at_first <= end][-1]), end


def deviations(task: Task, X_base_target: np.ndarray, executed: np.ndarray,
               taught_paths: list[np.ndarray]) -> np.ndarray:
    """Every deviation in metres: each true point to the nearest TCP sample (the robot stops on it); each
    true path sample to the executed path; and each executed sample while the robot plays a taught path
    (from reaching its first waypoint to leaving its last, `taught_paths` in the base frame) back to the
    nearest true path. Approach, lift and transfer moves come before and after: they are left out of the
    second direction, and any real departure from the path still shows in the first."""
    out = []
    for p_target in task.points:
        out.append(np.min(np.linalg.norm(executed - poses.apply(X_base_target, p_target), axis=1)))
    truths = [_densify(poses.apply(X_base_target, path)) for path in task.paths]
    nearest = np.full(len(executed), np.inf)
    for truth in truths:
        d_truth, _ = _polyline_distance(truth, executed)
        out += list(d_truth)
        nearest = np.minimum(nearest, _polyline_distance(executed, truth)[0])
    playing = np.zeros(len(executed), bool)
    done = 0  # paths are played in order: each window starts after the one before
    for path in taught_paths:
        window = _playing_window(executed, path, done)
        if window is not None:
            playing[window[0]:window[1] + 1] = True
            done = window[1] + 1
    if truths:
        out += list(nearest[playing])
    return np.array(out)


def taught_in_base(progress: TeachingProgress | None, X_base_target: np.ndarray) -> list[np.ndarray]:
    if progress is None:
        return []
    return [poses.apply(X_base_target, np.atleast_2d(o.points)) for o in progress.objects]


def run_task(user: ScriptedUser, task: Task, X_base_target_true: np.ndarray, start_vision=None) -> TaskOutcome:
    """start_vision(task) starts the teaching camera on the task's recording and returns a stopper; None:
    the camera already loops the task's recording (make demo)."""
    log: list[str] = []
    echo = user.echo
    user.echo = lambda line: (log.append(line), echo(line))
    try:
        if start_vision is None:
            progress = user.teach(task, from_first_frame=True)
        else:
            stop_vision = start_vision(task)
            try:
                progress = user.teach(task)
            finally:
                stop_vision()
        played = user.play()
    finally:
        user.echo = echo
    executed = user.executed_path()
    if played is None or not played.ok or len(executed) < 2:
        raise RuntimeError(f"task {task.key}: playback failed: {played.feedback if played else 'no answer'}")
    taught = taught_in_base(progress, X_base_target_true)
    splines_base = [t for t, o in zip(taught, progress.objects if progress else []) if o.kind == "spline"]
    d = deviations(task, X_base_target_true, executed, splines_base)
    splines = sum(len(o.points) for o in progress.objects if o.kind == "spline") if progress else 0
    truth = [poses.apply(X_base_target_true, np.atleast_2d(p_target)) for p_target in task.points + task.paths]
    return TaskOutcome(task.key, progress.program if progress else "", float(d.max() * 1000), float(d.mean() * 1000),
                    splines, executed, taught, truth, log)


def plot(outcome: TaskOutcome, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 6))
    for i, t in enumerate(outcome.truth_base):
        t = np.atleast_2d(t)
        ax.plot(t[:, 0] * 1000, t[:, 1] * 1000, "k-" if len(t) > 1 else "k+", lw=3, alpha=0.3, ms=14,
                label="true path" if i == 0 else None)
    for i, t in enumerate(outcome.taught_base):
        ax.plot(t[:, 0] * 1000, t[:, 1] * 1000, "o--", color="tab:blue", ms=4, lw=1,
                label="taught (waypoints)" if i == 0 else None)
    e = outcome.executed
    ax.plot(e[:, 0] * 1000, e[:, 1] * 1000, "-", color="tab:red", lw=1, label="executed TCP (sim)")
    everything = np.vstack([np.atleast_2d(t) for t in outcome.truth_base])
    lo, hi = everything.min(axis=0) * 1000 - 25, everything.max(axis=0) * 1000 + 25
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel("x in the robot base frame (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_aspect("equal")
    ax.set_title(f"task ({outcome.task}) {outcome.program}: max deviation {outcome.max_mm:.2f} mm")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def summary(outcome: TaskOutcome) -> str:
    return json.dumps({"task": outcome.task, "program": outcome.program, "max_mm": round(outcome.max_mm, 3),
                       "mean_mm": round(outcome.mean_mm, 3), "spline_waypoints": outcome.spline_waypoints})


class SimulatedCell(ProcessCell):
    """The services of the loop as processes on their own broker: fsm, teaching, playback, the simulated
    UR10, the robot bridge and hand-eye. Entering runs the robot calibration once (its X_base_target is
    what playback uses); start_vision(task) plays a task's recording through the vision service."""

    SERVICES = ("fsm", "teaching", "playback", "sim_robot", "robot_bridge", "handeye")

    def __init__(self, root: Path, recordings: Path, echo=print, vision_env: dict[str, str] | None = None,
                 handeye_views: int = 15):
        super().__init__(root)
        self.handeye_views = handeye_views
        self.recordings, self.echo = Path(recordings), echo
        self.vision_env = vision_env or {}  # e.g. another filter setting to compare
        self.handeye = None

    def __enter__(self) -> SimulatedCell:
        from services.cli.robot import RobotSession, handeye_lines
        from testbed.loopback import free_controller_host

        host = free_controller_host()
        calibration = self.root / "robot_calibration.yaml"
        database = self.root / "programs.db"
        self.tcp_trace = self.root / "tcp_trace.csv"
        self.start(self.SERVICES, {
            "sim_robot": {"NOCODE_HOST": host, "NOCODE_TRACE_PATH": str(self.tcp_trace)},
            "robot_bridge": {"NOCODE_UR__HOST": host, "NOCODE_STATE_RATE_HZ": "50"},
            "handeye": {"NOCODE_OUTPUT_PATH": str(calibration), **FAST_HANDEYE},
            "teaching": {"NOCODE_DATABASE": str(database)},
            "playback": {"NOCODE_DATABASE": str(database), "NOCODE_CALIBRATION": str(calibration),
                         "NOCODE_CODE_DIR": str(self.root / "programs")}})
        try:
            with RobotSession(self.bus_settings, "cell1", timeout_s=30) as robot:
                robot.wait_state()
                self.echo("== Robot calibration (hand-eye) in the simulated cell")
                self.handeye = robot.run_handeye(self.handeye_views)
            for line in handeye_lines(self.handeye):
                self.echo("  " + line)
            if not self.handeye.ok:
                raise RuntimeError(f"hand-eye calibration failed: {self.handeye.reason}")
        except BaseException:
            self.__exit__()
            raise
        return self

    def start_vision(self, task: Task):
        from testbed.harness import ServiceProcess

        path = recording(task, self.recordings)
        # every frame, as fast as the service goes: in real time a busy machine drops frames (a CI run kept 80
        # of a contour's 180), and what is taught would depend on the load, not on the recording
        proc = ServiceProcess("vision", self.broker.files, env={
            "NOCODE_SOURCE__PATH": str(path), "NOCODE_SOURCE__REAL_TIME": "false", "NOCODE_SOURCE__LOOP": "false",
            "NOCODE_CALIBRATION__PROFILES_DIR": str(self.root / "profiles"), "NOCODE_PREVIEW__RATE_HZ": "0",
            **self.vision_env}).start()
        proc.wait_online(timeout_s=60)
        self.procs.append(proc)
        return proc.stop

    def user(self) -> ScriptedUser:
        return ScriptedUser(self.bus_settings, "cell1", self.echo, self.tcp_trace)
