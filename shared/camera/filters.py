"""Smoothing of the tracked point. A One Euro filter (Casiez et al.) on the frames' own timestamps smooths what
was measured: its cut-off rises with speed, so a held point is steady and a moving one does not lag (a moving
average of 5 frames lagged 5 mm RMS on a traced circle). A constant-velocity Kalman filter (filterpy), fed the
same measurements, predicts the point through short dropouts."""

from __future__ import annotations

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from OneEuroFilter import OneEuroFilter

from shared.camera.config import TrackingConfig
from shared.messages import TrackingState


class FingertipFilter:
    def __init__(self, max_predicted: int, min_cutoff_hz: float = 0.5, beta: float = 300.0,
                 d_cutoff_hz: float = 0.3, measurement_sigma_m: float = 0.002, accel_sigma: float = 2.0):
        self.max_predicted = max_predicted
        self.euro = (min_cutoff_hz, beta, d_cutoff_hz)
        self.measurement_var = measurement_sigma_m**2
        self.accel_var = accel_sigma**2
        self._models: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self.reset()

    @classmethod
    def from_config(cls, cfg: TrackingConfig) -> FingertipFilter:
        return cls(cfg.max_predicted_frames, cfg.min_cutoff_hz, cfg.beta, cfg.d_cutoff_hz)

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
        self.axes = [OneEuroFilter(30.0, *self.euro) for _ in range(3)]
        self.predicted = 0
        self.last_stamp: float | None = None

    def step(self, stamp_s: float, measured: np.ndarray | None) -> tuple[TrackingState, np.ndarray | None]:
        """One frame at the camera's timestamp: the measured position (or None) in, the tracking state and
        the filtered position out."""
        dt = 1 / 30 if self.last_stamp is None else max(stamp_s - self.last_stamp, 1e-3)
        self.last_stamp = stamp_s
        if measured is not None:
            if self.kf is None:
                self.kf = self._new_filter(measured)
            else:
                self._predict(dt)
                self.kf.update(measured)
            self.predicted = 0
            return TrackingState.tracked, np.array([f(float(x), stamp_s) for f, x in zip(self.axes, measured)])
        if self.kf is not None and self.predicted < self.max_predicted:
            self._predict(dt)
            self.predicted += 1
            p = self.kf.x[[0, 2, 4]].copy()
            for f, x in zip(self.axes, p):
                f(float(x), stamp_s)  # the smoothing goes on from the prediction when the hand is back
            return TrackingState.predicted, p
        self.reset()
        return TrackingState.lost, None
