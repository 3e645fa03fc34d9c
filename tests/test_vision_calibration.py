"""The finger calibration's model: an offset along the camera's ray to the point (depth reads the finger's top,
not its apex) and one across it in the finger's frame, measured on one reference, valid across the table."""

import numpy as np
import pytest

from services.vision.calibration import Calibrator, FingerProfile, ProfileStore, finger_frame, ray

P_TARGET_CAMERA = np.array([0.12, -0.25, 0.62])  # the camera above the table, off to one side
REFERENCE = np.array([0.0, -0.05, 0.0])
POINTING = np.array([0.6, 0.8, -0.2])  # the finger's direction while it is held on the reference
ALONG_M = 0.0016  # the depth reads 1.6 mm too far


def across_the_reference_ray(c_finger):
    """c_finger less its part along the reference's ray, in the finger frame: one reference tells the two
    offsets apart only so (a part along that ray is depth's)."""
    R, u = finger_frame(POINTING), ray(REFERENCE, P_TARGET_CAMERA)
    return R.T @ (np.eye(3) - np.outer(u, u)) @ R @ c_finger


ACROSS_FINGER_M = across_the_reference_ray(np.array([-0.004, 0.0008, 0.001]))  # 4 mm short of the apex


def seen(p_target, direction_target):
    """Where a tracker with those biases reads the fingertip at p_target."""
    return p_target + ALONG_M * ray(p_target, P_TARGET_CAMERA) - finger_frame(direction_target) @ ACROSS_FINGER_M


def test_one_reference_corrects_the_depths_bias_along_every_points_own_ray():
    pointing = POINTING
    calibrator = Calibrator("t", REFERENCE, min_samples=3)
    for jitter in (-2e-4, 0.0, 2e-4):
        calibrator.add(seen(REFERENCE, pointing) + jitter, pointing, P_TARGET_CAMERA)
    profile = calibrator.finish()
    assert profile.along_ray_m == pytest.approx(-ALONG_M, abs=5e-5)
    whole = np.median([finger_frame(pointing).T @ (REFERENCE - seen(REFERENCE, pointing))], axis=0)
    for corner in ([-0.15, 0.15, 0.0], [0.15, 0.15, 0.0], [-0.15, -0.15, 0.02]):
        p = np.array(corner)
        direction = np.array([-0.8, 0.6, -0.1])  # another way of pointing, too
        corrected = profile.apply(seen(p, direction), direction, P_TARGET_CAMERA)
        assert np.linalg.norm(corrected - p) < 5e-5, corner
        # the whole offset kept in the finger frame is right only where the ray is the reference's
        constant = seen(p, direction) + finger_frame(direction) @ whole
        assert np.linalg.norm(constant - p) > 3e-4, corner


def test_a_profile_saved_before_the_ray_split_loads_and_applies_as_it_did(tmp_path):
    (tmp_path / "ann.json").write_text('{"user": "ann", "offset_finger_m": [0.001, 0.0, 0.002], "samples": 12}')
    profile = ProfileStore(tmp_path).load("ann")
    assert profile.along_ray_m == 0.0
    p = np.array([0.05, 0.05, 0.0])
    assert np.allclose(profile.apply(p, None, P_TARGET_CAMERA), p + [0.001, 0.0, 0.002])
    assert FingerProfile(user="x").apply(p, None, P_TARGET_CAMERA) == pytest.approx(p)
