"""Board and marker poses in a still of the robot camera (OpenCV's ChArUco and ArUco detectors)."""

from __future__ import annotations

import cv2
import numpy as np

from shared.poses import matrix

MIN_CORNERS = 8


def _dictionary(name: str):
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


class BoardDetector:
    def __init__(self, dictionary: str, squares: tuple[int, int], square_m: float, marker_m: float):
        self.board = cv2.aruco.CharucoBoard(squares, square_m, marker_m, _dictionary(dictionary))
        self.detector = cv2.aruco.CharucoDetector(self.board)

    def X_camera_board(self, gray: np.ndarray, K: np.ndarray, dist=None) -> tuple[np.ndarray | None, int, float]:
        """Pose of the board frame in the camera, the corners used and the RMS reprojection error (px)."""
        corners, ids, _, _ = self.detector.detectBoard(gray)
        if ids is None or len(ids) < MIN_CORNERS:
            return None, 0 if ids is None else len(ids), 0.0
        obj, img = self.board.matchImagePoints(corners, ids)
        ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=cv2.SOLVEPNP_ITERATIVE)
        if not ok:
            return None, len(ids), 0.0
        rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, dist, rvec, tvec)
        projected, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
        rms = float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - img.reshape(-1, 2)) ** 2, axis=1))))
        return matrix(cv2.Rodrigues(rvec)[0], tvec), len(ids), rms


class MarkerDetector:
    """The target marker; its frame as the vision service's: x right, y up, z out of the table."""

    def __init__(self, dictionary: str, marker_id: int, size_m: float):
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self.detector = cv2.aruco.ArucoDetector(_dictionary(dictionary), params)
        self.marker_id = marker_id
        h = size_m / 2
        self.object_points = np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]], dtype=np.float64)

    def X_camera_target(self, gray: np.ndarray, K: np.ndarray, dist=None) -> np.ndarray | None:
        corners, ids, _ = self.detector.detectMarkers(gray)
        if ids is None or self.marker_id not in ids.ravel():
            return None
        c = corners[list(ids.ravel()).index(self.marker_id)].reshape(4, 2).astype(np.float64)
        ok, rvec, tvec = cv2.solvePnP(self.object_points, c, K, dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if not ok:
            return None
        rvec, tvec = cv2.solvePnPRefineLM(self.object_points, c, K, dist, rvec, tvec)
        return matrix(cv2.Rodrigues(rvec)[0], tvec)
