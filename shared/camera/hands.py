"""Hand trackers behind one small interface; MediaPipe's Tasks HandLandmarker (VIDEO mode) by default."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from shared.camera.config import TrackingConfig

INDEX_PIP, INDEX_DIP, INDEX_TIP = 6, 7, 8
PALM = (0, 5, 9, 13, 17)  # wrist and the finger bases: their mean is the palm centre


@dataclass(frozen=True)
class HandLandmarks:
    pixels: np.ndarray  # 21 x 2, colour image pixels
    score: float
    view: tuple[int, int, int, int] | None = None  # the image region (x0, y0, x1, y1) the tracker saw; None: all


def region_of_interest(roi: tuple[float, float, float, float] | None, shape: tuple[int, ...]) -> tuple[int, ...]:
    """Pixel box (x0, y0, x1, y1) of `roi` (fractions of the image) in an image of `shape`; None: the centred
    square, as tall as the image."""
    height, width = shape[:2]
    if roi is None:
        side = min(width, height)
        x0, y0 = (width - side) // 2, (height - side) // 2
        return x0, y0, x0 + side, y0 + side
    return (round(roi[0] * width), round(roi[1] * height), round(roi[2] * width), round(roi[3] * height))


class HandTracker(Protocol):
    def detect(self, rgb: np.ndarray, stamp_ms: int) -> HandLandmarks | None: ...

    def close(self) -> None: ...


class TrackerError(RuntimeError):
    pass


class MediaPipeHandTracker:
    """MediaPipe on a region of the image. Its palm detector sees the image shrunk to 192x192 px: on a whole
    848x480 frame a hand 70 cm below the camera is ~35 px there and is often missed (measured: 9 of 12 crops
    missed in some scenes); the centred square makes it 1.8 times larger, and every crop was found."""

    def __init__(self, model_path: Path, min_detection: float = 0.5, min_tracking: float = 0.5,
                 roi: tuple[float, float, float, float] | None = None):
        if not Path(model_path).is_file():
            raise TrackerError(f"hand model {model_path} not found: run `make setup` "
                               "(python -m shared.camera.hand_model) or point tracking.model_path at a "
                               "hand_landmarker.task")
        import mediapipe as mp
        from mediapipe.tasks.python import BaseOptions, vision

        self._mp = mp
        options = vision.HandLandmarkerOptions(
            base_options=BaseOptions(model_asset_path=str(model_path)), running_mode=vision.RunningMode.VIDEO,
            num_hands=1, min_hand_detection_confidence=min_detection, min_hand_presence_confidence=min_tracking,
            min_tracking_confidence=min_tracking)
        try:
            self._landmarker = vision.HandLandmarker.create_from_options(options)
        except (RuntimeError, ValueError) as exc:
            raise TrackerError(f"cannot load the hand model {model_path}: {exc}") from None
        self._last_ms = -1
        self.roi = roi

    @classmethod
    def from_config(cls, cfg: TrackingConfig) -> MediaPipeHandTracker:
        return cls(cfg.model_path, cfg.min_detection_confidence, cfg.min_tracking_confidence, cfg.roi)

    def detect(self, rgb: np.ndarray, stamp_ms: int) -> HandLandmarks | None:
        stamp_ms = max(int(stamp_ms), self._last_ms + 1)  # VIDEO mode wants strictly increasing stamps
        self._last_ms = stamp_ms
        x0, y0, x1, y1 = region_of_interest(self.roi, rgb.shape)
        image = self._mp.Image(image_format=self._mp.ImageFormat.SRGB, data=np.ascontiguousarray(rgb[y0:y1, x0:x1]))
        result = self._landmarker.detect_for_video(image, stamp_ms)
        if not result.hand_landmarks:
            return None
        pixels = np.array([[x0 + p.x * (x1 - x0), y0 + p.y * (y1 - y0)] for p in result.hand_landmarks[0]])
        score = result.handedness[0][0].score if result.handedness else 1.0
        return HandLandmarks(pixels, float(score), (x0, y0, x1, y1))

    def close(self) -> None:
        self._landmarker.close()
