"""Rigid poses as 4x4 matrices and as UR-style poses (x, y, z, rotation vector): the robot side's one
conversion, in monogram notation (X_base_tcp is the TCP frame in the base frame). Metres and radians."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def matrix(R: np.ndarray, t) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = R, np.ravel(t)
    return X


def to_matrix(pose) -> np.ndarray:
    """[x, y, z, rx, ry, rz] → 4x4."""
    return matrix(Rotation.from_rotvec(pose[3:6]).as_matrix(), pose[:3])


def to_pose(X: np.ndarray) -> tuple[float, ...]:
    """4x4 → (x, y, z, rx, ry, rz)."""
    return (*map(float, X[:3, 3]), *map(float, Rotation.from_matrix(X[:3, :3]).as_rotvec()))
