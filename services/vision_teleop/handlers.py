"""Palm centre at camera rate on `vision_teleop/hand`; tracking lost is said at once (the teleop service
stops the robot on it)."""

from __future__ import annotations

import time

from services.vision_teleop import preview
from services.vision_teleop.config import VisionTeleopSettings
from services.vision_teleop.pipeline import PalmPipeline
from shared import topics
from shared.bus import Bus
from shared.camera.hands import TrackerError, hand_tracker
from shared.camera.loop import CameraLoop, check_source, vec
from shared.camera.preview import preview_due
from shared.camera.source import RealSenseSource
from shared.config import ConfigError
from shared.messages import CameraState, CameraStatus, HandPosition, PreviewImage, TeleopStatus


class VisionTeleopService:
    def __init__(self, settings: VisionTeleopSettings, bus: Bus):
        check_source(settings.source, settings.filters, settings.tracking)
        self.settings, self.bus = settings, bus
        self.loop = CameraLoop(lambda: RealSenseSource(settings.source, settings.filters), settings.source.retry_s,
                               self._report, self._on_frame, self._on_open)
        self.finished = self.loop.ended if settings.source.exit_at_end else None  # shared/runner.py stops then
        self.camera_id = ""
        self.pipeline: PalmPipeline | None = None
        self.tracker = None
        self.teleop: TeleopStatus | None = None  # drawn on the preview: the locked box and the offset
        self._last_preview = 0.0
        bus.subscribe(topics.TELEOP_STATUS, self._on_teleop, publisher="teleop")

    def start(self) -> None:
        try:
            self.tracker = hand_tracker(self.settings.tracking)
        except TrackerError as exc:
            raise ConfigError(str(exc)) from None
        self.loop.start()

    def stop(self) -> None:
        self.loop.stop()
        if self.tracker is not None:
            self.tracker.close()

    def _on_open(self, source) -> None:
        self.camera_id = getattr(source, "serial", "") or source.description
        self.pipeline = PalmPipeline(source.intrinsics, self.tracker, self.settings.tracking)

    def _on_frame(self, source, frame) -> None:
        tracking, p_camera, hand = self.pipeline.process(frame)
        latency = max(time.perf_counter() - frame.received_s, 0.0)
        self.bus.publish(topics.HAND, HandPosition(
            camera=self.camera_id, frame_number=frame.number, frame_stamp=frame.stamp_s, tracking=tracking,
            p_camera=vec(p_camera), latency_s=latency))
        rate, now = self.settings.preview.rate_hz, time.monotonic()
        if preview_due(self._last_preview, now, rate):
            self._last_preview = now
            p = self.settings.preview
            jpeg, w, h = preview.render(frame.color, source.intrinsics, hand, p_camera, self.teleop, p.width,
                                        p.jpeg_quality)
            self.bus.publish(topics.PREVIEW, PreviewImage(frame_number=frame.number, captured_at=time.time() - latency,
                                                          width=w, height=h, jpeg_base64=jpeg))

    def _on_teleop(self, status: TeleopStatus, _topic: str) -> None:
        self.teleop = status

    def _report(self, state: CameraState, detail: str) -> None:
        self.bus.publish(topics.CAMERA, CameraStatus(camera=self.camera_id or detail, state=state, detail=detail,
                                                     fps=float(self.settings.source.fps)))
