"""The vision service: camera frames in a worker thread → fingertip, marker, camera status, preview and
calibration results on the bus. The FSM's forwarded `calibrate` starts a per-user finger calibration."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

import numpy as np

from services.vision.calibration import CalibrationFailed, Calibrator, ProfileStore
from services.vision.config import VisionSettings
from services.vision.pipeline import FingertipObservation, FingertipPipeline
from services.vision.preview import PreviewRenderer
from shared import poses, topics
from shared.bus import Bus
from shared.camera.hands import HandTracker, TrackerError, hand_tracker
from shared.camera.loop import CameraLoop, check_source, vec
from shared.camera.preview import preview_due
from shared.camera.source import CameraSource, RealSenseSource
from shared.commands import Command, Mode
from shared.config import ConfigError
from shared.messages import (
    CalibrationResult,
    CameraState,
    CameraStatus,
    FingertipPose,
    MarkerStatus,
    ModeCommand,
    PreviewImage,
    TrackingState,
)

log = logging.getLogger(__name__)


class VisionService:
    def __init__(self, settings: VisionSettings, bus: Bus, make_source: Callable[[], CameraSource] | None = None,
                 make_tracker: Callable[[], HandTracker] | None = None):
        check_source(settings.source, settings.filters, settings.tracking)
        self.settings = settings
        self.bus = bus
        self.store = ProfileStore(settings.calibration.profiles_dir)
        self.profile = self.store.load(settings.calibration.user)
        self.make_tracker = make_tracker or (lambda: hand_tracker(settings.tracking))
        self.loop = CameraLoop(make_source or (lambda: RealSenseSource(settings.source, settings.filters)),
                               settings.source.retry_s, self._report_camera, self._on_frame, self._on_open)
        self.finished = self.loop.ended if settings.source.exit_at_end else None  # shared/runner.py stops then
        self.pipeline: FingertipPipeline | None = None
        self.preview: PreviewRenderer | None = None
        self.camera_id = ""
        self._calibrator: Calibrator | None = None
        self._calibration_ends: float | None = None
        self._lock = threading.Lock()
        self._last_preview = 0.0
        self._last_marker: tuple | None = None
        self._last_marker_at = 0.0
        self._tracker: HandTracker | None = None
        self.bus.subscribe(topics.MODE_COMMAND, self.on_mode_command, publisher="fsm")

    def start(self) -> None:
        try:
            self._tracker = self.make_tracker()
        except TrackerError as exc:
            raise ConfigError(str(exc)) from None
        self.loop.start()

    def stop(self) -> None:
        self.loop.stop()
        if self._tracker is not None:
            self._tracker.close()

    # ---- commands ------------------------------------------------------------------------------------

    def on_mode_command(self, command: ModeCommand, topic: str) -> None:
        if command.mode is Mode.teaching and command.command is Command.calibrate:
            user = str(command.slots.get("name") or self.settings.calibration.user)
            self.begin_calibration(user)

    def begin_calibration(self, user: str) -> None:
        cfg = self.settings.calibration
        with self._lock:
            self._calibrator = Calibrator(user, np.asarray(cfg.reference_target), cfg.min_samples, cfg.max_distance_m)
            self._calibration_ends = None  # set from the next frame's camera time
        log.info("calibrating the fingertip of %s", user)

    def _calibrate(self, obs: FingertipObservation) -> None:
        with self._lock:
            cal = self._calibrator
            if cal is None:
                return
            if self._calibration_ends is None:
                self._calibration_ends = obs.stamp_s + self.settings.calibration.duration_s
            if obs.tracking is TrackingState.tracked and obs.p_target_raw is not None:
                cal.add(obs.p_target_raw, obs.direction_target, obs.p_target_camera)
            elapsed_enough = obs.stamp_s >= self._calibration_ends
            # a slow machine drops frames: keep collecting (up to 5x the duration) until there are enough
            gave_up = obs.stamp_s >= self._calibration_ends + 4 * self.settings.calibration.duration_s
            if not (elapsed_enough and len(cal.offsets) >= cal.min_samples) and not gave_up:
                return
            self._calibrator = None
        try:
            profile = cal.finish()
        except CalibrationFailed as exc:
            self.bus.publish(topics.CALIBRATION, CalibrationResult(user=cal.user, ok=False, reason=str(exc),
                                                                   samples=len(cal.offsets)))
            return
        self.store.save(profile)
        self.profile = profile
        self.pipeline.profile = profile
        self.bus.publish(topics.CALIBRATION, CalibrationResult(
            user=profile.user, ok=True, offset_finger_mm=tuple(1000 * v for v in profile.offset_finger_m),
            along_ray_mm=1000 * profile.along_ray_m,
            samples=profile.samples, residual_mm=profile.residual_mm))

    # ---- frames (camera thread) ----------------------------------------------------------------------

    def _on_open(self, source: CameraSource) -> None:
        # a fresh pipeline: nothing predicted from before a fault is passed off as fresh
        self.camera_id = getattr(source, "serial", "") or source.description
        self.pipeline = FingertipPipeline(source.intrinsics, self._tracker, self.settings.marker,
                                          self.settings.tracking, self.profile, self.settings.finger)
        p = self.settings.preview
        self.preview = PreviewRenderer(source.intrinsics, p.width, p.jpeg_quality, self.settings.marker.size_m)

    def _on_frame(self, source: CameraSource, frame) -> None:
        obs = self.pipeline.process(frame)
        self._calibrate(obs)
        latency = max(time.perf_counter() - frame.received_s, 0.0)
        captured_at = time.time() - latency
        self.bus.publish(topics.FINGERTIP, FingertipPose(
            camera=self.camera_id, frame_number=frame.number, frame_stamp=frame.stamp_s, captured_at=captured_at,
            tracking=TrackingState(obs.tracking.value), in_target_frame=obs.p_target is not None,
            p_target=vec(obs.p_target), rvec_target=vec(obs.rvec_target), p_camera=vec(obs.p_camera),
            confidence=min(max(obs.confidence, 0.0), 1.0), latency_s=latency,
            user=self.profile.user))
        self._publish_marker(obs)
        self.preview.remember(obs)
        rate = self.settings.preview.rate_hz
        now = time.monotonic()
        if preview_due(self._last_preview, now, rate):
            self._last_preview = now
            jpeg, w, h = self.preview.render(frame.color, obs)
            self.bus.publish(topics.PREVIEW, PreviewImage(
                frame_number=frame.number, captured_at=captured_at,
                width=w, height=h, jpeg_base64=jpeg))

    def _publish_marker(self, obs: FingertipObservation) -> None:
        m = obs.marker
        key = (m.detected, m.X_camera_target is not None)
        now = time.monotonic()
        if key == self._last_marker and now - self._last_marker_at < 1.0:
            return
        self._last_marker, self._last_marker_at = key, now
        X = m.X_camera_target
        self.bus.publish(topics.MARKER, MarkerStatus(
            camera=self.camera_id, detected=m.detected, valid=X is not None,
            X_camera_target=None if X is None else poses.to_pose(X),
            reprojection_px=m.reprojection_px, views_averaged=m.views))

    def _report_camera(self, state: CameraState, detail: str) -> None:
        self.bus.publish(topics.CAMERA, CameraStatus(camera=self.camera_id or detail, state=state, detail=detail,
                                                     fps=float(self.settings.source.fps)))
