"""From the fingertip frames between `begin` and `end` to robot waypoints: drop outliers (distance to the
median of the neighbours), smooth (Savitzky-Golay), then simplify to a tolerance (Ramer-Douglas-Peucker)
so the robot gets a few dozen waypoints, not 300 jittery ones."""

from __future__ import annotations

import numpy as np
from rdp import rdp

from services.teaching.config import SplineProcessing


def preload() -> None:
    """scipy.ndimage and scipy.signal take 2-3 s to import here: the service loads them in the background
    after it is online instead of before."""
    import scipy.ndimage
    import scipy.signal  # noqa: F401


def reject_outliers(points: np.ndarray, limit_m: float) -> np.ndarray:
    if len(points) < 5:
        return points
    from scipy.ndimage import median_filter  # see preload()

    median = median_filter(points, size=(5, 1), mode="nearest")
    return points[np.linalg.norm(points - median, axis=1) <= limit_m]


def smooth(points: np.ndarray, window: int) -> np.ndarray:
    window = min(window if window % 2 else window + 1, len(points) if len(points) % 2 else len(points) - 1)
    if window < 3:
        return points
    from scipy.signal import savgol_filter  # see preload()

    out = savgol_filter(points, window, 2, axis=0, mode="interp")
    out[0], out[-1] = points[0], points[-1]  # the ends are where the user began and ended
    return out


def largest_unseen_move(raw: np.ndarray, frame_numbers: np.ndarray) -> tuple[float, int]:
    """The farthest (m) the fingertip moved between two frames with frames missed between them, and how
    many were missed there; (0, 0) without a gap. A frame number that does not go up (the camera restarted)
    is a gap of unknown length (-1 missed)."""
    steps = np.diff(np.asarray(frame_numbers, np.int64))
    gaps = np.flatnonzero(steps != 1)
    if not len(gaps):
        return 0.0, 0
    moves = np.linalg.norm(np.diff(np.asarray(raw, float), axis=0), axis=1)
    k = gaps[np.argmax(moves[gaps])]
    return float(moves[k]), int(steps[k] - 1) if steps[k] > 1 else -1


def process(raw: np.ndarray, cfg: SplineProcessing) -> np.ndarray:
    points = reject_outliers(np.asarray(raw, float), cfg.outlier_mm / 1000)
    points = smooth(points, cfg.smoothing_frames)
    simplified = rdp(points, epsilon=cfg.tolerance_mm / 1000)
    return np.asarray(simplified, float)
