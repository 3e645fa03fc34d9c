"""The project's one pose representation: a rigid transform is a 4x4 homogeneous matrix (numpy), named in
monogram style: X_a_b is frame b's pose in frame a, p_a a point in frame a, X_a_c = X_a_b @ X_b_c.
Metres and radians. Conversions to other encodings happen at the edges only: UR-style poses (x, y, z and a
rotation vector, the wire's Pose6), OpenCV's (rvec, tvec), scipy Rotations."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation


def matrix(R, t) -> np.ndarray:
    """From a 3x3 rotation matrix (or a scipy Rotation) and a translation."""
    X = np.eye(4)
    X[:3, :3] = R.as_matrix() if isinstance(R, Rotation) else R
    X[:3, 3] = np.ravel(t)
    return X


def pose(translation, rotvec=(0.0, 0.0, 0.0)) -> np.ndarray:
    return matrix(rotvec_matrix(rotvec), translation)


def to_matrix(pose6) -> np.ndarray:
    """UR pose [x, y, z, rx, ry, rz] (the wire's Pose6) → 4x4."""
    return pose(pose6[:3], pose6[3:6])


def to_pose(X: np.ndarray) -> tuple[float, ...]:
    """4x4 → UR pose (x, y, z, rx, ry, rz)."""
    return (*map(float, X[:3, 3]), *map(float, matrix_rotvec(X[:3, :3])))


def from_rvec_tvec(rvec, tvec) -> np.ndarray:
    """OpenCV's (rvec, tvec) of an object seen by a camera: X_camera_object."""
    return pose(np.ravel(tvec), np.ravel(rvec))


def quat_matrix(q) -> np.ndarray:
    """Rotation matrix of a unit quaternion (x, y, z, w), scipy's order, without scipy's per-call cost (for
    loops that run every control cycle)."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


# Rotation vector <-> matrix without scipy's per-call cost (0.05 ms from, 0.2 ms to a rotation vector on these
# machines, against a few microseconds here): the simulated controller converts several each 8 ms cycle.


def rotvec_matrix(rotvec) -> np.ndarray:
    """3x3 rotation matrix of a rotation vector (axis times angle, rad): Rodrigues' formula."""
    r = np.ravel(np.asarray(rotvec, float))
    angle = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    K = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    if angle < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + (math.sin(angle) / angle) * K + ((1.0 - math.cos(angle)) / (angle * angle)) * (K @ K)


def matrix_rotvec(R) -> np.ndarray:
    """Rotation vector (angle in [0, π]) of a 3x3 rotation matrix, through its unit quaternion taken on its
    largest component (Shepperd's method: exact near 180° too, where the angle's sine vanishes)."""
    m = np.asarray(R, float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    candidates = (m[0, 0], m[1, 1], m[2, 2], trace)
    i = max(range(4), key=candidates.__getitem__)
    if i == 3:
        w = math.sqrt(1.0 + trace) / 2.0
        x, y, z = (m[2, 1] - m[1, 2]) / (4 * w), (m[0, 2] - m[2, 0]) / (4 * w), (m[1, 0] - m[0, 1]) / (4 * w)
    else:
        j, k = (i + 1) % 3, (i + 2) % 3
        v = [0.0, 0.0, 0.0]
        v[i] = math.sqrt(max(0.0, 1.0 + m[i, i] - m[j, j] - m[k, k])) / 2.0
        v[j], v[k] = (m[j, i] + m[i, j]) / (4 * v[i]), (m[k, i] + m[i, k]) / (4 * v[i])
        w = (m[k, j] - m[j, k]) / (4 * v[i])
        x, y, z = v
    if w < 0:  # the same rotation, the short way round
        x, y, z, w = -x, -y, -z, -w
    n = math.sqrt(x * x + y * y + z * z)
    if n == 0.0:
        return np.zeros(3)
    return np.array([x, y, z]) * (2.0 * math.atan2(n, w) / n)


def inverse(X: np.ndarray) -> np.ndarray:
    R, t = X[:3, :3], X[:3, 3]
    return matrix(R.T, -R.T @ t)


def apply(X_a_b: np.ndarray, p_b) -> np.ndarray:
    """Points of frame b (shape (3,) or (N, 3)) in frame a."""
    p_b = np.asarray(p_b, float)
    return p_b @ X_a_b[:3, :3].T + X_a_b[:3, 3]


def rotation(X: np.ndarray) -> Rotation:
    return Rotation.from_matrix(X[:3, :3])


def rotvec(X: np.ndarray) -> np.ndarray:
    return matrix_rotvec(X[:3, :3])


def mean(Xs) -> np.ndarray:
    """Average of nearby poses: mean translation, chordal mean rotation."""
    Xs = list(Xs)
    return matrix(Rotation.from_matrix(np.array([X[:3, :3] for X in Xs])).mean(), np.mean([X[:3, 3] for X in Xs], 0))


def difference(X_a: np.ndarray, X_b: np.ndarray) -> tuple[float, float]:
    """(distance m, angle rad) between two poses."""
    delta = inverse(X_a) @ X_b
    return float(np.linalg.norm(delta[:3, 3])), float(rotation(delta).magnitude())
