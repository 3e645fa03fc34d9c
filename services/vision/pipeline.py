"""Per frame: hand landmarks → the fingertip's apex (services/vision/apex.py) in the camera frame → One Euro
smoothing (Kalman through dropouts) → marker (target) frame → per-user finger offset."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from services.vision.apex import ApexOffsets, locate_apex
from services.vision.calibration import FingerProfile
from services.vision.config import FingerModel, MarkerConfig
from services.vision.marker import MarkerEstimator, MarkerObservation
from shared import poses
from shared.camera.config import TrackingConfig
from shared.camera.filters import FingertipFilter
from shared.camera.geometry import Intrinsics, rotation_between
from shared.camera.hands import INDEX_DIP, INDEX_PIP, INDEX_TIP, HandLandmarks, HandTracker
from shared.camera.source import Frame
from shared.messages import TrackingState

Z_AXIS = np.array([0.0, 0.0, 1.0])


@dataclass
class FingertipObservation:
    frame_number: int
    stamp_s: float
    tracking: TrackingState
    p_camera: np.ndarray | None
    p_target: np.ndarray | None  # None without a target frame (or when lost)
    rvec_target: np.ndarray | None  # finger direction (landmark 7 → 8) as a rotation of the target z axis
    direction_target: np.ndarray | None
    confidence: float
    marker: MarkerObservation
    landmarks: HandLandmarks | None
    p_target_raw: np.ndarray | None = None  # before the finger offset, for calibration
    p_target_camera: np.ndarray | None = None  # the camera's origin in the target frame (with p_target_raw)
    timings_ms: dict[str, float] = field(default_factory=dict)


class FingertipPipeline:
    def __init__(self, intrinsics: Intrinsics, tracker: HandTracker, marker: MarkerConfig,
                 tracking: TrackingConfig, profile: FingerProfile, finger: FingerModel | None = None):
        self.intrinsics = intrinsics
        self.finger = finger or FingerModel()
        self.tracker = tracker
        self.marker = MarkerEstimator(marker, intrinsics)
        self.filter = FingertipFilter.from_config(tracking)
        self.tracking = tracking
        self.profile = profile
        self.offsets = ApexOffsets(self.finger.offset_frames, self.finger.beyond_tip)
        self._direction_camera: np.ndarray | None = None

    def process(self, frame: Frame) -> FingertipObservation:
        timings = {}
        t = time.perf_counter()
        hand = self.tracker.detect(frame.color, int(frame.stamp_s * 1000))
        timings["landmarks"] = (time.perf_counter() - t) * 1000
        t = time.perf_counter()
        marker = self.marker.update(frame)  # after the hand: it reads the depth, done meanwhile in its thread
        timings["marker"] = (time.perf_counter() - t) * 1000
        t = time.perf_counter()
        if hand is not None and not self._in_view(hand, frame.color.shape):
            # nothing to measure, and nothing to predict from: the finger is leaving or MediaPipe is unsure
            self.filter.reset()
            measured, tracking, p_camera = None, TrackingState.lost, None
        else:
            measured = self._measure(frame, hand) if hand is not None else None
            # smoothed along the table's axes: its normal, where the depth noise goes, harder
            R_target_camera = marker.X_camera_target[:3, :3].T if marker.X_camera_target is not None else None
            tracking, p_camera = self.filter.step(frame.stamp_s, measured, R_target_camera)
        if tracking is TrackingState.lost:
            self._direction_camera = None
            self.offsets.reset()  # another hand, or the same one turned, may come back
        obs = FingertipObservation(frame.number, frame.stamp_s, tracking, p_camera, None, None, None,
                                   hand.score if hand is not None and measured is not None else 0.0, marker, hand)
        X_camera_target = marker.X_camera_target
        if p_camera is not None and X_camera_target is not None:
            X_target_camera = poses.inverse(X_camera_target)
            obs.p_target_raw = poses.apply(X_target_camera, p_camera)
            obs.p_target_camera = X_target_camera[:3, 3]
            if self._direction_camera is not None:
                obs.direction_target = X_target_camera[:3, :3] @ self._direction_camera
                obs.rvec_target = rotation_between(Z_AXIS, obs.direction_target).as_rotvec()
            obs.p_target = self.profile.apply(obs.p_target_raw, obs.direction_target, obs.p_target_camera)
        timings["geometry"] = (time.perf_counter() - t) * 1000
        timings["filters"] = frame.filter_s * 1000  # within the others: depth is processed when first read
        obs.timings_ms = timings
        return obs

    def _in_view(self, hand: HandLandmarks, shape: tuple[int, ...]) -> bool:
        """The fingertip and its joint inside the region the tracker saw, clear of its edge, on a hand
        MediaPipe is sure of."""
        x0, y0, x1, y1 = hand.view or (0, 0, shape[1], shape[0])
        margin = self.tracking.border_px
        pixels = hand.pixels[[INDEX_DIP, INDEX_TIP]]
        inside = np.all((pixels >= [x0 + margin, y0 + margin]) & (pixels <= [x1 - 1 - margin, y1 - 1 - margin]))
        return bool(inside) and hand.score >= self.tracking.min_hand_score

    def _measure(self, frame: Frame, hand: HandLandmarks) -> np.ndarray | None:
        f = self.finger
        apex = locate_apex(frame, self.intrinsics, hand.pixels[INDEX_TIP], hand.pixels[INDEX_DIP],
                           hand.pixels[INDEX_PIP], f.radius_m, self.offsets, f.min_contrast)
        if apex is None:
            return None
        self._direction_camera = apex.direction_camera
        return apex.p_camera
