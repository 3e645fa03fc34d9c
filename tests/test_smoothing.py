"""The fingertip's smoothing (shared/camera/filters.py) along the table's axes: the depth noise, along the
table's normal, is damped harder than the motion across the table is lagged."""

import numpy as np
from scipy.spatial.transform import Rotation

from shared.camera.filters import FingertipFilter
from shared.messages import TrackingState

FPS = 30.0
TILT = Rotation.from_euler("x", 160, degrees=True).as_matrix()  # R_target_camera: a camera looking down, tilted 20°


def teaching_filter() -> FingertipFilter:
    return FingertipFilter(6, 0.5, 300.0, 1.0, normal=(0.3, 100.0, 0.3))  # config/vision.yaml's


def run(f: FingertipFilter, p_camera: np.ndarray, R=None) -> np.ndarray:
    out = []
    for k, p in enumerate(p_camera):
        state, q = f.step(k / FPS, p, R)
        assert state is TrackingState.tracked
        out.append(q)
    return np.array(out)


def noisy_along_normal(p_target: np.ndarray, sigma_m: float, seed: int) -> np.ndarray:
    """Points of the target frame seen by the camera, with depth-like noise along the table's normal."""
    noise = np.zeros_like(p_target)
    noise[:, 2] = np.random.default_rng(seed).normal(0, sigma_m, len(p_target))
    return (p_target + noise) @ TILT  # p_camera = R_camera_target @ p_target, R_camera_target = TILT.T


def in_target(p_camera: np.ndarray) -> np.ndarray:
    return p_camera @ TILT.T


def test_a_held_point_is_steadier_along_the_normal_with_its_own_smoothing():
    held = np.tile([0.02, -0.03, 0.55], (150, 1))
    measured = noisy_along_normal(held, 0.0015, seed=1)
    normal = in_target(run(teaching_filter(), measured, TILT))[30:, 2].std()
    same = in_target(run(FingertipFilter(6, 0.5, 300.0, 1.0), measured, TILT))[30:, 2].std()
    assert normal < 0.5 * same, (normal, same)
    assert normal < 0.0004


def test_a_circle_traced_on_the_table_is_not_lagged_by_the_normals_smoothing():
    """Smoothed along the camera's depth axis instead, the circle's share of depth (the camera's tilt) lags."""
    t = np.arange(150) / FPS
    w = 2 * np.pi / 4.0  # one turn in 4 s: 0.094 m/s at r = 60 mm
    circle = np.c_[0.06 * np.cos(w * t), 0.06 * np.sin(w * t), np.full_like(t, 0.55)]
    measured = noisy_along_normal(circle, 0.0015, seed=2)
    err_table = np.linalg.norm(in_target(run(teaching_filter(), measured, TILT)) - circle, axis=1)[30:]
    err_camera = np.linalg.norm(in_target(run(teaching_filter(), measured)) - circle, axis=1)[30:]
    assert np.sqrt(np.mean(err_table**2)) < 0.8 * np.sqrt(np.mean(err_camera**2))
    assert np.sqrt(np.mean(err_table**2)) < 0.001


def test_axes_that_turn_do_not_make_the_point_jump():
    """The marker found (or the camera bumped) mid-track: the smoothing goes on from where it was."""
    # a little noise: the smoothed point then differs from the latest measurement, which a restarted
    # smoothing would jump to (0.28 mm here)
    held = (np.tile([0.0, 0.0, 0.5], (60, 1)) + np.random.default_rng(4).normal(0, 0.0002, (60, 3))) @ TILT
    f = teaching_filter()
    before = run(f, held[:30])  # camera axes: no marker yet
    state, after = f.step(30 / FPS, held[30], TILT)
    assert np.linalg.norm(after - before[-1]) < 1e-4
