"""The teleoperation camera's per-frame work: the palm centre in that camera's frame."""

from __future__ import annotations

import numpy as np

from shared.camera.config import TrackingConfig
from shared.camera.depth import surface_depth
from shared.camera.filters import FingertipFilter
from shared.camera.geometry import Intrinsics
from shared.camera.hands import PALM, HandLandmarks, HandTracker
from shared.camera.source import Frame
from shared.messages import TrackingState


class PalmPipeline:
    """The teleoperation camera: the palm centre in that camera's frame, with the same dropout bridging."""

    def __init__(self, intrinsics: Intrinsics, tracker: HandTracker, tracking: TrackingConfig):
        self.intrinsics = intrinsics
        self.tracker = tracker
        self.filter = FingertipFilter.from_config(tracking)

    def process(self, frame: Frame) -> tuple[TrackingState, np.ndarray | None, HandLandmarks | None]:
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
