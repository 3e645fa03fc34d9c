"""From the fingertip frames between `begin` and `end` to robot waypoints: drop outliers (distance to the
median of the neighbours), smooth (Savitzky-Golay), then simplify to a tolerance (Ramer-Douglas-Peucker)
so the robot gets a few dozen waypoints, not 300 jittery ones."""

from __future__ import annotations

import numpy as np
from rdp import rdp
from scipy.ndimage import median_filter
from scipy.signal import savgol_filter

from services.teaching.config import SplineProcessing


def reject_outliers(points: np.ndarray, limit_m: float) -> np.ndarray:
    if len(points) < 5:
        return points
    median = median_filter(points, size=(5, 1), mode="nearest")
    return points[np.linalg.norm(points - median, axis=1) <= limit_m]


def smooth(points: np.ndarray, window: int) -> np.ndarray:
    window = min(window if window % 2 else window + 1, len(points) if len(points) % 2 else len(points) - 1)
    if window < 3:
        return points
    out = savgol_filter(points, window, 2, axis=0, mode="interp")
    out[0], out[-1] = points[0], points[-1]  # the ends are where the user began and ended
    return out


def process(raw: np.ndarray, cfg: SplineProcessing) -> np.ndarray:
    points = reject_outliers(np.asarray(raw, float), cfg.outlier_mm / 1000)
    points = smooth(points, cfg.smoothing_frames)
    simplified = rdp(points, epsilon=cfg.tolerance_mm / 1000)
    return np.asarray(simplified, float)
