"""Per frame: hand landmarks → fingertip pixel → robust depth → camera frame → Kalman + moving average →
marker (target) frame → per-user finger offset. Also the palm centre for the teleoperation camera."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from services.vision.calibration import FingerProfile
from services.vision.camera import Frame
from services.vision.config import MarkerConfig, TrackingConfig
from services.vision.filters import FingertipFilter, Tracking
from services.vision.geometry import Intrinsics, rotation_between
from services.vision.marker import MarkerEstimator, MarkerObservation
from services.vision.tracker import INDEX_DIP, INDEX_TIP, PALM, HandLandmarks, HandTracker

Z_AXIS = np.array([0.0, 0.0, 1.0])


def surface_depth(frame: Frame, center: np.ndarray, radius: float, band_m: float = 0.005) -> float | None:
    """Depth of the nearest surface in a disc of the aligned depth image (the finger, not the table behind
    it): valid pixels within `band_m` of the 10th percentile, averaged; None when too few are valid."""
    h, w = frame.depth.shape
    r = int(max(2, round(radius)))
    u, v = int(round(center[0])), int(round(center[1]))
    x0, x1, y0, y1 = max(u - r, 0), min(u + r + 1, w), max(v - r, 0), min(v + r + 1, h)
    if x1 <= x0 or y1 <= y0:
        return None
    patch = frame.depth[y0:y1, x0:x1]
    yy, xx = np.mgrid[y0:y1, x0:x1]
    values = patch[((xx - u) ** 2 + (yy - v) ** 2 <= r * r) & (patch > 0)].astype(np.float64) * frame.depth_scale
    if values.size < 5:
        return None
    near = np.percentile(values, 10)
    inliers = values[values <= near + band_m]
    return float(inliers.mean())


@dataclass
class FingertipObservation:
    frame_number: int
    stamp_s: float
    tracking: Tracking
    p_camera: np.ndarray | None
    p_target: np.ndarray | None  # None without a target frame (or when lost)
    rvec_target: np.ndarray | None  # finger direction (landmark 7 → 8) as a rotation of the target z axis
    direction_target: np.ndarray | None
    confidence: float
    marker: MarkerObservation
    landmarks: HandLandmarks | None
    p_target_raw: np.ndarray | None = None  # before the finger offset, for calibration
    timings_ms: dict[str, float] = field(default_factory=dict)


class FingertipPipeline:
    def __init__(self, intrinsics: Intrinsics, tracker: HandTracker, marker: MarkerConfig,
                 tracking: TrackingConfig, profile: FingerProfile):
        self.intrinsics = intrinsics
        self.tracker = tracker
        self.marker = MarkerEstimator(marker, intrinsics)
        self.filter = FingertipFilter(tracking.max_predicted_frames, tracking.smoothing_window)
        self.profile = profile
        self._direction_camera: np.ndarray | None = None

    def process(self, frame: Frame) -> FingertipObservation:
        timings = {"filters": frame.filter_s * 1000}
        t = time.perf_counter()
        marker = self.marker.update(frame.color, frame.stamp_s)
        timings["marker"] = (time.perf_counter() - t) * 1000
        t = time.perf_counter()
        hand = self.tracker.detect(frame.color, int(frame.stamp_s * 1000))
        timings["landmarks"] = (time.perf_counter() - t) * 1000
        t = time.perf_counter()
        measured = self._measure(frame, hand) if hand is not None else None
        tracking, p_camera = self.filter.step(frame.stamp_s, measured)
        if tracking is Tracking.lost:
            self._direction_camera = None
        obs = FingertipObservation(frame.number, frame.stamp_s, tracking, p_camera, None, None, None,
                                   hand.score if hand is not None and measured is not None else 0.0, marker, hand)
        X_camera_target = marker.X_camera_target
        if p_camera is not None and X_camera_target is not None:
            X_target_camera = X_camera_target.inv()
            obs.p_target_raw = X_target_camera.apply(p_camera)
            if self._direction_camera is not None:
                obs.direction_target = X_target_camera.rotation.apply(self._direction_camera)
                obs.rvec_target = rotation_between(Z_AXIS, obs.direction_target).as_rotvec()
            obs.p_target = self.profile.apply(obs.p_target_raw, obs.direction_target)
        timings["geometry"] = (time.perf_counter() - t) * 1000
        obs.timings_ms = timings
        return obs

    def _measure(self, frame: Frame, hand: HandLandmarks) -> np.ndarray | None:
        tip, dip = hand.pixels[INDEX_TIP], hand.pixels[INDEX_DIP]
        length = float(np.linalg.norm(dip - tip))
        # sample a little behind the apex: the apex pixel itself often sits on the silhouette edge
        z = surface_depth(frame, tip + 0.35 * (dip - tip), max(3.0, 0.3 * length))
        if z is None:
            return None
        p_tip = self.intrinsics.deproject(*tip, z)
        z_dip = surface_depth(frame, dip, max(3.0, 0.3 * length))
        if z_dip is not None:
            direction = p_tip - self.intrinsics.deproject(*dip, z_dip)
            if np.linalg.norm(direction) > 1e-4:
                self._direction_camera = direction / np.linalg.norm(direction)
        return p_tip


class PalmPipeline:
    """The teleoperation camera: the palm centre in that camera's frame, with the same dropout bridging."""

    def __init__(self, intrinsics: Intrinsics, tracker: HandTracker, tracking: TrackingConfig):
        self.intrinsics = intrinsics
        self.tracker = tracker
        self.filter = FingertipFilter(tracking.max_predicted_frames, tracking.smoothing_window)

    def process(self, frame: Frame) -> tuple[Tracking, np.ndarray | None, HandLandmarks | None]:
        hand = self.tracker.detect(frame.color, int(frame.stamp_s * 1000))
        measured = None
        if hand is not None:
            center = hand.pixels[list(PALM)].mean(axis=0)
            span = float(np.linalg.norm(hand.pixels[5] - hand.pixels[17]))
            z = surface_depth(frame, center, max(4.0, 0.3 * span), band_m=0.03)
            if z is not None:
                measured = self.intrinsics.deproject(*center, z)
        tracking, p_camera = self.filter.step(frame.stamp_s, measured)
        return tracking, p_camera, hand
