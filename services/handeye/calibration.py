"""cv2.calibrateHandEye with all five methods, their residuals and agreement, outlier views, and the
base-to-target average. Poses are 4x4 matrices in monogram notation (X_base_tcp, X_camera_board, ...)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from shared.poses import matrix

METHODS = {"tsai": cv2.CALIB_HAND_EYE_TSAI, "park": cv2.CALIB_HAND_EYE_PARK, "horaud": cv2.CALIB_HAND_EYE_HORAUD,
           "andreff": cv2.CALIB_HAND_EYE_ANDREFF, "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS}
AGREE_MM = 2.0  # a method this far from the methods' median disagrees (Andreff's translation often does)
AGREE_DEG = 0.2
OUTLIER_FACTOR = 3.0  # a view whose board residual exceeds this many times the median is dropped
OUTLIER_FLOOR_MM = 1.0


@dataclass(frozen=True)
class MethodResult:
    method: str
    X_tcp_camera: np.ndarray
    residual_mm: float
    residual_deg: float
    agrees: bool = True


@dataclass(frozen=True)
class Calibration:
    methods: list[MethodResult]
    chosen: MethodResult
    views_used: list[int]
    views_rejected: list[int]


def board_in_base(X_base_tcp: list[np.ndarray], X_camera_board: list[np.ndarray],
                  X_tcp_camera: np.ndarray) -> list[np.ndarray]:
    """X_base_board seen from each view: constant if the calibration is right."""
    return [a @ X_tcp_camera @ b for a, b in zip(X_base_tcp, X_camera_board)]


def average(poses: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean pose, and each pose's translation (m) and rotation (rad) deviation from it."""
    t = np.array([X[:3, 3] for X in poses])
    rots = Rotation.from_matrix(np.array([X[:3, :3] for X in poses]))
    mean = matrix(rots.mean().as_matrix(), t.mean(axis=0))
    dt = np.linalg.norm(t - mean[:3, 3], axis=1)
    dr = (rots * Rotation.from_matrix(mean[:3, :3]).inv()).magnitude()
    return mean, dt, dr


def _solve(X_base_tcp, X_camera_board, method: str) -> MethodResult:
    R, t = cv2.calibrateHandEye([X[:3, :3] for X in X_base_tcp], [X[:3, 3] for X in X_base_tcp],
                                [X[:3, :3] for X in X_camera_board], [X[:3, 3] for X in X_camera_board],
                                method=METHODS[method])
    X = matrix(R, t)
    _, dt, dr = average(board_in_base(X_base_tcp, X_camera_board, X))
    rms_mm, rms_deg = np.sqrt(np.mean(dt ** 2)) * 1000, np.degrees(np.sqrt(np.mean(dr ** 2)))
    return MethodResult(method, X, float(rms_mm), float(rms_deg))


def _with_agreement(results: list[MethodResult]) -> list[MethodResult]:
    t_median = np.median([r.X_tcp_camera[:3, 3] for r in results], axis=0)
    R_median = Rotation.from_matrix(np.array([r.X_tcp_camera[:3, :3] for r in results])).mean()
    out = []
    for r in results:
        off_mm = np.linalg.norm(r.X_tcp_camera[:3, 3] - t_median) * 1000
        off_deg = np.degrees((Rotation.from_matrix(r.X_tcp_camera[:3, :3]) * R_median.inv()).magnitude())
        out.append(MethodResult(r.method, r.X_tcp_camera, r.residual_mm, r.residual_deg,
                                bool(off_mm <= AGREE_MM and off_deg <= AGREE_DEG)))
    return out


def calibrate(X_base_tcp: list[np.ndarray], X_camera_board: list[np.ndarray]) -> Calibration:
    """Every method; the chosen one agrees with the consensus and leaves the smallest residual. Views the
    chosen result cannot explain (a bad detection) are dropped once and everything is solved again."""
    if len(X_base_tcp) < 3:
        raise ValueError(f"hand-eye calibration needs at least 3 views, got {len(X_base_tcp)}")
    used = list(range(len(X_base_tcp)))
    rejected: list[int] = []
    for _ in range(2):
        a, b = [X_base_tcp[i] for i in used], [X_camera_board[i] for i in used]
        results = _with_agreement([_solve(a, b, m) for m in METHODS])
        candidates = [r for r in results if r.agrees] or results
        chosen = min(candidates, key=lambda r: r.residual_mm + 10 * r.residual_deg)
        _, dt, _ = average(board_in_base(a, b, chosen.X_tcp_camera))
        limit = max(OUTLIER_FACTOR * float(np.median(dt)), OUTLIER_FLOOR_MM / 1000)
        bad = [used[i] for i in np.flatnonzero(dt > limit)]
        if not bad or len(used) - len(bad) < 5:
            break
        rejected += bad
        used = [i for i in used if i not in bad]
    return Calibration(results, chosen, used, rejected)


def base_target(X_base_tcp: list[np.ndarray], X_camera_target: list[np.ndarray],
                X_tcp_camera: np.ndarray) -> tuple[np.ndarray, float]:
    """Eq. 6 averaged over views: X_base_target = X_base_tcp X_tcp_camera X_camera_target; and its spread (mm)."""
    mean, dt, _ = average(board_in_base(X_base_tcp, X_camera_target, X_tcp_camera))
    return mean, float(np.sqrt(np.mean(dt ** 2)) * 1000)
