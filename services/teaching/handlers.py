"""The teaching mode: the FSM's forwarded commands (its sub-state is the FSM's: ready / calibrating /
recording) and the fingertip stream make points and splines. Every change is saved at once as a new program
version."""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from datetime import UTC, datetime

import numpy as np

from services.teaching import spline
from services.teaching.config import TeachingSettings
from shared import topics
from shared.bus import Bus
from shared.commands import IDLE_SUB_STATE, Command, Mode, ServiceEvent, TeachingState
from shared.messages import (
    CalibrationResult,
    FingertipPose,
    MarkerStatus,
    ModeCommand,
    ObjectView,
    TeachingProgress,
    TrackingState,
)
from shared.mode_service import ModeService
from shared.program import Program, Provenance, TaughtPoint, TaughtSpline
from shared.program_store import open_for_service

log = logging.getLogger(__name__)


@dataclass
class PendingTake:
    given_at: float  # UNIX s, when it was said
    deadline: float  # monotonic s
    window: list[FingertipPose] = field(default_factory=list)
    anchor: np.ndarray | None = None  # where the fingertip was when it was said (the first tracked frame)


@dataclass
class Recording:
    given_at: float  # UNIX s, when 'begin' was said
    frames: list[FingertipPose] = field(default_factory=list)
    lost: tuple[float, str] | None = None  # capture time of the first frame without the fingertip, and why


def view(obj) -> ObjectView:
    if obj.kind == "point":
        return ObjectView(kind="point", points=[obj.p_target])
    return ObjectView(kind="spline", points=obj.waypoints, raw_points=len(obj.raw))


class TeachingService(ModeService):
    mode = Mode.teaching

    def __init__(self, settings: TeachingSettings, bus: Bus):
        super().__init__(bus)
        self.answer: tuple[Command | None, bool, str] = (None, True, "")  # the latest answer shown
        self.settings = settings
        self.store = open_for_service(settings.database)
        self.program: Program | None = None
        self.version = 0
        self.history: deque[FingertipPose] = deque()  # the last history_s of frames, by capture time
        self.takes: deque[PendingTake] = deque()  # 'take point's in the order given; the first is averaging
        self.recording: Recording | None = None  # since "begin"; None when not recording
        self.marker: MarkerStatus | None = None
        self.last: FingertipPose | None = None
        bus.subscribe(topics.FINGERTIP, self._on_fingertip, publisher="vision")
        bus.subscribe(topics.MARKER, self._on_marker, publisher="vision")
        bus.subscribe(topics.CALIBRATION, self._on_calibration, publisher="vision")
        self.timer = threading.Thread(target=self._watch_timeouts, daemon=True, name="take-timeout")
        self.stopping = threading.Event()

    def start(self) -> None:
        self.timer.start()
        self._publish(None, True, "")
        threading.Thread(target=spline.preload, daemon=True, name="preload").start()

    def stop(self) -> None:
        self.stopping.set()

    # ---- outputs --------------------------------------------------------------------------------------------

    def on_sub_state(self) -> None:
        self._publish(*self.answer, log_it=False)  # the same answer, in the sub-state the FSM moved to

    def _publish(self, command: Command | None, ok: bool, feedback: str, log_it: bool = True) -> None:
        self.answer = (command, ok, feedback)
        if feedback and log_it:
            (log.info if ok else log.warning)("%s: %s", command.value if command else "-", feedback)
        p = self.program
        self.bus.publish(topics.TEACHING_PROGRESS, TeachingProgress(
            program=p.name if p else "", version=self.version,
            sub_state=self.sub_state.value if self.sub_state else IDLE_SUB_STATE,
            objects=[view(o) for o in p.objects] if p else [], command=command, ok=ok, feedback=feedback))

    def _save(self, note: str) -> None:
        self.version = self.store.save(self.program, note=note)

    # ---- inputs ---------------------------------------------------------------------------------------------

    def _on_marker(self, msg: MarkerStatus, _topic: str) -> None:
        self.marker = msg

    def _on_calibration(self, msg: CalibrationResult, _topic: str) -> None:
        """The vision service carries out `calibrate`; its result, good or bad, ends the calibrating state."""
        with self.lock:
            if self.sub_state is not TeachingState.calibrating:
                return
            if msg.ok:
                self.event(ServiceEvent.calibration_finished, msg.user)
                self._publish(Command.calibrate, True, f"finger calibrated for {msg.user} over {msg.samples} frames")
            else:
                self.event(ServiceEvent.command_failed, f"finger calibration failed: {msg.reason}")
                self._publish(Command.calibrate, False, f"finger calibration failed: {msg.reason}")

    def on_command(self, cmd: ModeCommand) -> None:
        handler = {
            Command.teaching_mode: self._new_program, Command.calibrate: self._calibrate,
            Command.take_point: self._take, Command.begin: self._begin, Command.end: self._end,
            Command.delete: self._delete, Command.home: self._home,
        }.get(cmd.command)
        if handler is not None:
            handler(cmd)

    def _on_fingertip(self, pose: FingertipPose, _topic: str) -> None:
        with self.lock:
            self.last = pose
            self.history.append(pose)
            while self.history[0].captured_at < pose.captured_at - self.settings.history_s:
                self.history.popleft()
            if self.takes:
                take = self.takes[0]
                if pose.captured_at >= take.given_at and self._take_frame(take, pose):
                    self._next_take()
            if self.recording is not None:
                self._record_frame(pose)

    def _since(self, given_at: float) -> list[FingertipPose]:
        return [p for p in self.history if p.captured_at >= given_at]

    # ---- commands -------------------------------------------------------------------------------------------

    def _new_program(self, _cmd: ModeCommand | None = None) -> None:
        stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%S")
        marker = self.marker
        self.program = Program(name=f"{self.settings.name_prefix}-{stamp}", provenance=Provenance(
            camera=marker.camera if marker else "",
            X_camera_target=marker.X_camera_target if marker and marker.valid else None))
        self.version = 0
        self._save("started")
        self._publish(Command.teaching_mode, True, f"teaching {self.program.name}")

    def _ensure_program(self) -> None:
        if self.program is None:  # the service restarted inside teaching mode: carry on in a new program
            self._new_program()

    def _calibrate(self, _cmd: ModeCommand) -> None:
        self._ensure_program()
        self._publish(Command.calibrate, True,
                      "calibrating: hold the fingertip on the middle of the marker's near edge")

    def _take(self, cmd: ModeCommand) -> None:
        """Queued behind a take still averaging (a quick second 'take point' must not drop the first); each
        averages the frames from when it was said, some of which may have arrived before the command."""
        self._ensure_program()
        self.takes.append(PendingTake(cmd.given_at, time.monotonic() + self.settings.take_point.timeout_s))
        if len(self.takes) == 1:
            self._next_take(pop=False)

    def _next_take(self, pop: bool = True) -> None:
        if pop:
            self.takes.popleft()
        while self.takes:
            take = self.takes[0]
            if not any(self._take_frame(take, p) for p in self._since(take.given_at)):
                return  # waits for more frames
            self.takes.popleft()

    def _take_frame(self, take: PendingTake, pose: FingertipPose) -> bool:
        """One frame for a take; True when the take is over (a point added, or refused)."""
        cfg = self.settings.take_point
        if pose.tracking is TrackingState.lost or not pose.in_target_frame:
            self._publish(Command.take_point, False, "no point taken: " + (
                "the fingertip is not tracked" if pose.tracking is TrackingState.lost
                else "no target frame (is the marker visible?)"))
            return True
        if pose.tracking is not TrackingState.tracked:
            return False  # a predicted frame is not a measurement
        # a point is where the finger was when it was said, never one it went on to (the next point's)
        p = np.asarray(pose.p_target)
        take.anchor = p if take.anchor is None else take.anchor
        if np.linalg.norm(p - take.anchor) * 1000 > cfg.max_move_mm:
            self._publish(Command.take_point, False, "no point taken: the fingertip did not hold still for "
                          f"{cfg.frames} frames where 'take point' was said and moved on; hold it on the point "
                          "and say 'take point' again")
            return True
        take.window = (take.window + [pose])[-cfg.frames:]
        if len(take.window) < cfg.frames:
            return False
        pts = np.array([p.p_target for p in take.window])
        mean = pts.mean(axis=0)
        if np.max(np.linalg.norm(pts - mean, axis=1)) * 1000 > cfg.stable_mm:
            return False  # still moving: wait for a steady window
        rvecs = [p.rvec_target for p in take.window if p.rvec_target is not None]
        point = TaughtPoint(p_target=tuple(map(float, mean)),
                            rvec_target=tuple(map(float, np.mean(rvecs, axis=0))) if rvecs else None,
                            frames=len(pts),
                            spread_mm=float(np.sqrt(np.mean(np.sum((pts - mean) ** 2, axis=1)))) * 1000)
        self._add(point, Command.take_point, "point {} at x {:.1f} y {:.1f} z {:.1f} mm".format(
            len(self.program.objects) + 1, *(1000 * mean)))
        return True

    def _watch_timeouts(self) -> None:
        while not self.stopping.wait(0.1):
            with self.lock:
                if self.takes and time.monotonic() > self.takes[0].deadline:
                    self._publish(Command.take_point, False, "no point taken: the fingertip did not hold still "
                                  f"for {self.settings.take_point.frames} frames")
                    self._next_take()
                rec = self.recording
                if rec is not None and rec.lost and time.time() - rec.lost[0] > self.settings.interrupt_after_s:
                    self.recording = None
                    self.event(ServiceEvent.recording_interrupted, rec.lost[1])
                    self._publish(Command.begin, False, f"recording interrupted ({rec.lost[1]}): its "
                                  f"{len(rec.frames)} frames are not kept; say 'begin' to record again")

    def _begin(self, cmd: ModeCommand) -> None:
        self._ensure_program()
        self.recording = Recording(cmd.given_at)
        for pose in self._since(cmd.given_at):
            self._record_frame(pose)
        self._publish(Command.begin, True, "recording: move the fingertip along the path, then say 'end'")

    def _record_frame(self, pose: FingertipPose) -> None:
        """A loss is not final at once: an 'end' said before it may still be on its way."""
        rec = self.recording
        if pose.captured_at < rec.given_at or rec.lost:
            return
        if pose.tracking is TrackingState.lost or not pose.in_target_frame:
            rec.lost = (pose.captured_at, "tracking lost" if pose.tracking is TrackingState.lost else "no target frame")
            return
        rec.frames.append(pose)

    def _end(self, cmd: ModeCommand) -> None:
        rec, self.recording = self.recording, None
        if rec is not None and rec.lost and rec.lost[0] <= cmd.given_at:
            self._publish(Command.end, False, f"spline not kept: {rec.lost[1]} before 'end'; say 'begin' to record "
                                              "again")
            return
        frames = [p for p in rec.frames if p.captured_at <= cmd.given_at] if rec else []
        cfg = self.settings.spline
        if len(frames) < cfg.min_frames:
            self._publish(Command.end, False, f"spline not kept: only {len(frames)} frames recorded")
            return
        raw = np.array([p.p_target for p in frames])
        unseen_m, missed = spline.largest_unseen_move(raw, [p.frame_number for p in frames])
        if unseen_m * 1000 > cfg.max_unseen_mm:
            missed_text = f"{missed} frames" if missed > 0 else "frames (the camera restarted)"
            self._publish(Command.end, False, f"spline not kept: the camera missed {missed_text} while the "
                          f"fingertip moved {unseen_m * 1000:.0f} mm (is the computer overloaded?); say 'begin' "
                          "to record again")
            return
        waypoints = spline.process(raw, cfg)
        rvecs = [p.rvec_target for p in frames if p.rvec_target is not None]
        obj = TaughtSpline(raw=[tuple(map(float, p)) for p in raw], waypoints=[tuple(map(float, p)) for p in waypoints],
                           rvec_target=tuple(map(float, np.mean(rvecs, axis=0))) if rvecs else None,
                           tolerance_mm=cfg.tolerance_mm)
        self._add(obj, Command.end, f"spline {len(self.program.objects) + 1}: {len(raw)} frames → "
                                    f"{len(waypoints)} waypoints")

    def _add(self, obj, command: Command, feedback: str) -> None:
        if self.last is not None:
            self.program.provenance.finger_calibration = self.last.user
            self.program.provenance.user = self.last.user
        self.program.objects.append(obj)
        self._save(command.value)
        self._publish(command, True, feedback)

    def _delete(self, _cmd: ModeCommand) -> None:
        self._ensure_program()
        if not self.program.objects:
            self._publish(Command.delete, False, "nothing to delete")
            return
        gone = self.program.objects.pop()
        self._save("delete")
        self._publish(Command.delete, True, f"deleted the last {gone.kind}")

    def _home(self, _cmd: ModeCommand) -> None:
        self.takes.clear()
        self.recording = None
        name = self.program.name if self.program else ""
        self._publish(Command.home, True, f"{name} saved" if name else "")
