"""The pose module's own rotation-vector conversions against scipy's and OpenCV's, where they are hardest:
no rotation, tiny ones, and half turns (where the angle's sine vanishes and the axis must come from the
diagonal)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from shared import poses


def rotvecs():
    rng = np.random.default_rng(7)
    axes = rng.normal(size=(60, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, np.pi, 30), [0.0, 1e-13, 1e-9, 1e-6, 1e-3],
                             np.pi - np.array([0.0, 1e-12, 1e-9, 1e-6, 1e-3]), np.full(20, np.pi)])
    vs = axes * angles[:, None]
    return [*vs, np.array([np.pi, 0, 0]), np.array([0, np.pi, 0]), np.array([0, 0, -np.pi]), np.zeros(3)]


@pytest.mark.parametrize("v", rotvecs(), ids=lambda v: f"{np.linalg.norm(v):.3g}rad")
def test_rotation_vectors_convert_as_scipy_and_opencv_do(v):
    R = poses.rotvec_matrix(v)
    np.testing.assert_allclose(R, Rotation.from_rotvec(v).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(R, cv2.Rodrigues(v)[0], atol=1e-12)
    back = poses.matrix_rotvec(R)
    assert np.linalg.norm(back) <= np.pi + 1e-12
    # the same rotation (at a half turn, v and -v are both right) and, below a half turn, the same vector
    np.testing.assert_allclose(poses.rotvec_matrix(back), R, atol=1e-12)
    if np.linalg.norm(v) < np.pi - 1e-6:
        np.testing.assert_allclose(back, v, atol=1e-12)
        np.testing.assert_allclose(back, Rotation.from_matrix(R).as_rotvec(), atol=1e-12)


def test_a_ur_pose_round_trips():
    X = poses.pose([0.4, -0.2, 0.7], [2.9, -0.3, 0.8])
    np.testing.assert_allclose(poses.to_matrix(poses.to_pose(X)), X, atol=1e-12)
    np.testing.assert_allclose(poses.to_pose(X), [0.4, -0.2, 0.7, 2.9, -0.3, 0.8], atol=1e-12)
