"""Smoothing of the tracked point. A One Euro filter (Casiez et al.) per axis, on the frames' own timestamps,
smooths what was measured: its cut-off rises with speed, so a held point is steady and a moving one does not
lag (a moving average of 5 frames lagged 5 mm RMS on a traced circle). The axes are the table's when the
caller knows them: the depth noise lies mostly along the table's normal and the motion of a finger on the
table mostly across it, so the normal gets its own, harder, smoothing. A constant-velocity Kalman filter
(filterpy), fed the same measurements in the camera frame, predicts the point through short dropouts."""

from __future__ import annotations

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from OneEuroFilter import OneEuroFilter

from shared.camera.config import TrackingConfig
from shared.messages import TrackingState


class FingertipFilter:
    _REALIGN_RAD = np.radians(1.0)  # axes that turned more than this (camera bumped, marker found) are taken anew

    def __init__(self, max_predicted: int, min_cutoff_hz: float = 0.5, beta: float = 300.0,
                 d_cutoff_hz: float = 0.3, measurement_sigma_m: float = 0.002, accel_sigma: float = 2.0,
                 normal: tuple[float, float, float] | None = None):
        self.max_predicted = max_predicted
        across = (min_cutoff_hz, beta, d_cutoff_hz)
        self.euro = (across, across, normal or across)
        self.measurement_var = measurement_sigma_m**2
        self.accel_var = accel_sigma**2
        self._models: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self.reset()

    @classmethod
    def from_config(cls, cfg: TrackingConfig) -> FingertipFilter:
        return cls(cfg.max_predicted_frames, cfg.min_cutoff_hz, cfg.beta, cfg.d_cutoff_hz, normal=cfg.normal)

    def _new_filter(self, p: np.ndarray) -> KalmanFilter:
        kf = KalmanFilter(dim_x=6, dim_z=3)  # state [x, vx, y, vy, z, vz]
        kf.x = np.array([p[0], 0, p[1], 0, p[2], 0.0])
        kf.H = np.zeros((3, 6))
        kf.H[0, 0] = kf.H[1, 2] = kf.H[2, 4] = 1.0
        kf.R *= self.measurement_var
        kf.P *= 0.01
        return kf

    def _predict(self, dt: float) -> None:
        key = round(dt, 4)  # frames come at the camera's period: build F and Q once per period
        if key not in self._models:
            self._models[key] = (np.kron(np.eye(3), np.array([[1.0, key], [0.0, 1.0]])),
                                 Q_discrete_white_noise(dim=2, dt=key, var=self.accel_var, block_size=3))
        self.kf.F, self.kf.Q = self._models[key]
        self.kf.predict()

    def reset(self) -> None:
        self.kf: KalmanFilter | None = None
        self.axes: list[OneEuroFilter] | None = None
        self.R_axes_camera = np.eye(3)  # the smoothing's axes (rows) in the camera frame
        self.smoothed_camera: np.ndarray | None = None
        self.last_smoothed_s: float | None = None
        self.predicted = 0
        self.last_stamp: float | None = None

    def _smooth(self, p_camera: np.ndarray, stamp_s: float, R_axes_camera: np.ndarray | None) -> np.ndarray:
        R = np.eye(3) if R_axes_camera is None else np.asarray(R_axes_camera, float)
        turned = np.arccos(np.clip((np.trace(R @ self.R_axes_camera.T) - 1) / 2, -1.0, 1.0))
        if self.axes is None or turned > self._REALIGN_RAD:
            previous = self.smoothed_camera
            self.axes = [OneEuroFilter(30.0, *euro) for euro in self.euro]
            self.R_axes_camera = R
            if previous is not None and self.last_smoothed_s is not None and self.last_smoothed_s < stamp_s:
                for f, x in zip(self.axes, R @ previous):  # go on from where the smoothing was
                    f(float(x), self.last_smoothed_s)
        q = self.R_axes_camera @ p_camera
        self.smoothed_camera = self.R_axes_camera.T @ np.array([f(float(x), stamp_s) for f, x in zip(self.axes, q)])
        self.last_smoothed_s = stamp_s
        return self.smoothed_camera

    def step(self, stamp_s: float, measured: np.ndarray | None,
             R_axes_camera: np.ndarray | None = None) -> tuple[TrackingState, np.ndarray | None]:
        """One frame at the camera's timestamp: the measured position in the camera frame (or None) in, the
        tracking state and the filtered position out. R_axes_camera: the axes to smooth along, as rows in
        the camera frame, the third the table's normal (the target frame's: R_target_camera); None: the
        camera's own."""
        dt = 1 / 30 if self.last_stamp is None else max(stamp_s - self.last_stamp, 1e-3)
        self.last_stamp = stamp_s
        if measured is not None:
            if self.kf is None:
                self.kf = self._new_filter(measured)
            else:
                self._predict(dt)
                self.kf.update(measured)
            self.predicted = 0
            return TrackingState.tracked, self._smooth(np.asarray(measured, float), stamp_s, R_axes_camera).copy()
        if self.kf is not None and self.predicted < self.max_predicted:
            self._predict(dt)
            self.predicted += 1
            p = self.kf.x[[0, 2, 4]].copy()
            self._smooth(p, stamp_s, R_axes_camera)  # the smoothing goes on from the prediction when the hand is back
            return TrackingState.predicted, p
        self.reset()
        return TrackingState.lost, None
