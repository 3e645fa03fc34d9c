"""The vision pipeline on recordings played through the real RealSense SDK path (post-processing,
alignment) and the real MediaPipe model, against the recordings' ground truth."""

import numpy as np
import pytest

from services.vision.apex import ApexOffsets
from services.vision.calibration import Calibrator, FingerProfile
from services.vision.config import MarkerConfig
from services.vision.marker import SETTLED_EVERY
from services.vision.pipeline import FingertipPipeline
from shared import poses
from shared.camera.config import FilterConfig, SourceConfig, TrackingConfig
from shared.camera.hands import hand_tracker
from shared.camera.source import CameraError, RealSenseSource
from shared.messages import TrackingState
from testbed.vision import scenarios as S
from tests.vision_support import LONG_DROPOUT, SHORT_DROPOUT, error_mm, fault_scenario, make, tuning_scene, unseen_scene

MARKER = MarkerConfig(hold_s=2.0)  # the recording covers the marker for 2.5 s


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    return make(tmp_path_factory.mktemp("vision") / "faults.db3", fault_scenario())


@pytest.fixture(scope="module")
def observations(recording):
    """Every frame of the recording through the pipeline, calibrating on the calibration segment."""
    return [(truth["label"], obs) for truth, obs in run_through(recording, "calibrate")]


def segment(observations, label):
    return [obs for lab, obs in observations if lab == label]


def test_every_frame_arrives_in_order(recording, observations):
    assert [obs.frame_number for _, obs in observations] == list(range(1, len(recording.labels()) + 1))


def test_detection_holds_from_the_second_frame_of_each_hold(observations):
    for label in ("calibrate", "T5", "T5 again", "T4"):
        frames = segment(observations, label)
        assert all(obs.tracking is TrackingState.tracked for obs in frames[1:]), label


def test_points_in_the_marker_frame_match_the_truth_after_calibration(recording, observations):
    for label in ("T5", "T5 again", "T4"):
        settled = [obs for obs in segment(observations, label)][6:]
        truth = recording.truth["frames"][settled[0].frame_number - 1]["p_target"]
        errors = [error_mm(obs.p_target, truth) for obs in settled]
        assert max(errors) < 4.0, f"{label}: {np.round(errors, 1)}"
        # per frame; a take averages the settled frames (the filter trades this jitter for no lag when moving:
        # see TrackingConfig.beta; make bench-vision reports it against the design's 0.5 mm)
        assert np.std([obs.p_target for obs in settled], axis=0).max() < 0.0008, "static jitter above 0.8 mm"


def test_finger_direction_follows_the_finger(recording, observations):
    settled = segment(observations, "T5")[6:]
    truth_dir = np.array(recording.truth["frames"][settled[0].frame_number - 1]["finger_dir_target"])
    for obs in settled:
        cos = np.dot(obs.direction_target[:2], truth_dir[:2]) / np.linalg.norm(obs.direction_target[:2])
        assert cos > np.cos(np.deg2rad(10))
        assert obs.rvec_target is not None


def test_short_dropout_is_bridged_and_flagged(observations):
    bridged = segment(observations, "short dropout")
    assert len(bridged) == SHORT_DROPOUT
    assert all(obs.tracking is TrackingState.predicted and obs.p_target is not None for obs in bridged)
    assert segment(observations, "T5 again")[1].tracking is TrackingState.tracked


def test_long_dropout_reports_lost_and_the_hand_is_reacquired(observations):
    gap = segment(observations, "long dropout")
    assert len(gap) == LONG_DROPOUT
    limit = TrackingConfig().max_predicted_frames
    assert all(obs.tracking is TrackingState.predicted for obs in gap[:limit])
    assert all(obs.tracking is TrackingState.lost and obs.p_target is None for obs in gap[limit:])
    assert segment(observations, "T4")[1].tracking is TrackingState.tracked


def test_covered_marker_leaves_no_target_frame_after_the_hold(observations):
    covered = segment(observations, "marker covered")
    hold_frames = int(MARKER.hold_s * 30)
    # the hold runs from the last confirmed sighting: a settled pose is re-checked every SETTLED_EVERY frames
    assert all(obs.p_target is not None for obs in covered[: hold_frames - SETTLED_EVERY - 2])
    late = covered[hold_frames + 5:]
    assert late and all(obs.p_target is None and obs.marker.X_camera_target is None for obs in late)
    assert all(obs.tracking is TrackingState.tracked and obs.p_camera is not None for obs in late), \
        "the hand is still tracked in the camera frame"


def test_the_target_frame_lies_in_the_table_plane_the_depth_measures(recording, observations):
    """From its four corners alone the marker's plane tilted and sat millimetres off (0.9-5 mm at the targets):
    the depth on the marker fixes it, so a point on the table is on the table across the work area."""
    X = recording.truth["X_target_color"]
    X_camera_target_true = poses.inverse(poses.pose(X["translation"], X["rotvec"]))
    X_camera_target = next(obs.marker.X_camera_target for lab, obs in observations if lab == "T4")
    for name, p in S.target_grid(height=0.0).items():
        seen = poses.apply(poses.inverse(X_camera_target), poses.apply(X_camera_target_true, p))
        assert abs(seen[2]) < 1.0e-3, f"{name} {1000 * seen[2]:.2f} mm off the table plane"
        assert np.linalg.norm(seen[:2] - p[:2]) < 1.5e-3, f"{name} {1000 * (seen - p)} mm"


def run_through(recording, calibrate_label: str | None = None):
    """Every frame through a fresh pipeline; the profile from the frames labelled `calibrate_label`."""
    source = RealSenseSource(SourceConfig(path=recording.path, real_time=False), FilterConfig())
    source.open()
    tracker = hand_tracker(TrackingConfig())
    pipeline = FingertipPipeline(source.intrinsics, tracker, MARKER, TrackingConfig(), FingerProfile(user="t"))
    calibrator = Calibrator("t", S.CALIBRATION_REFERENCE, 10)
    seen = []
    for frame in source.frames():
        truth = recording.frame(frame.number)
        obs = pipeline.process(frame)
        if truth["label"] == calibrate_label and obs.tracking is TrackingState.tracked and obs.p_target_raw is not None:
            calibrator.add(obs.p_target_raw, obs.direction_target, obs.p_target_camera)
        elif calibrate_label and calibrator.offsets and pipeline.profile.samples == 0:
            pipeline.profile = calibrator.finish()
        seen.append((truth, obs))
    source.close()
    tracker.close()
    return seen


def test_one_calibration_holds_across_the_table_for_a_hand_and_cell_never_tuned_on(tmp_path):
    """A hand crop outside the tuning set, in a drawn cell (camera height, tilt, table, light, hand size, left
    or right), the finger pitched toward the table: after the user's calibration on the marker's near edge,
    held points at the near and far corners of the work area and in its middle are where the fingertip is.
    (A single landmark offset measured at the marker lost 3-7 mm toward the far side: issue 14.)"""
    t = S.target_grid()
    frames = S.absent(3, "start") + S.calibration(30, 0.0, 0.17)
    for name, pitch in (("T1", 0.0), ("T5", 0.3), ("T9", 0.15), ("T3", 0.3), ("T7", 0.0)):
        frames += S.move(t[name] + [0.03, -0.02, 0.0], t[name], 8, "approach", 0.1, pitch)
        frames += S.hold(t[name], 14, name, 0.1, pitch)
    seen = run_through(make(tmp_path / "unseen.db3", frames, scene=unseen_scene(2)), "calibrate")
    for name in ("T1", "T5", "T9", "T3", "T7"):
        settled = [(truth, obs) for truth, obs in seen if truth["label"] == name][6:]
        assert all(obs.tracking is TrackingState.tracked for _, obs in settled), name
        mean = np.mean([obs.p_target for _, obs in settled], axis=0)
        assert error_mm(mean, settled[0][0]["p_target"]) < 4.0, f"{name}: {1000 * (mean - settled[0][0]['p_target'])}"


@pytest.mark.parametrize("hand,draw", [("four_0c960166", (555, 1, 231)), ("rock_15cb4e8b", (555, 5, 744))])
def test_a_small_hand_with_its_fingers_on_the_marker_sheet_is_found_and_calibrates(tmp_path, hand, draw):
    """The camera 66 cm up, a small hand (a tuning crop) held on the calibration reference, its fingers on the
    marker's white sheet: the palm detector scored them 0.32 and 0.035 on the whole search region (0.5
    needed), so the user could not calibrate (in 5 of 24 drawn cells). A closer window finds them: around the
    faint palm, or at a corner of the region."""
    t5 = S.target_grid()["T5"]
    frames = S.absent(3, "start") + S.calibration(40, 0.0, 0.17)
    frames += S.move(S.CALIBRATION_REFERENCE, t5, 10, "approach") + S.hold(t5, 14, "T5")
    seen = run_through(make(tmp_path / "small.db3", frames, scene=tuning_scene(hand, draw)), "calibrate")
    calibrating = [obs for truth, obs in seen if truth["label"] == "calibrate"]
    assert all(obs.tracking is TrackingState.tracked for obs in calibrating[10:])
    settled = [(truth, obs) for truth, obs in seen if truth["label"] == "T5"][6:]
    mean = np.mean([obs.p_target for _, obs in settled], axis=0)
    assert error_mm(mean, t5) < 2.0, "calibrated: a held point is where the fingertip is"


def test_a_fingertip_just_before_the_marker_sheet_is_not_taken_to_the_printed_border(tmp_path):
    """T2 is 1 cm before the marker's near edge: the fingertip ends on the white sheet 2-3 px before the black
    border. Measured against the median of the colours past the fingertip (white and black) the sheet looked
    like finger, and the apex went to the border in most frames: 4.4-5.7 mm off in 3 of 24 drawn cells (here,
    with the default filter, 2.9 mm toward the border)."""
    t = S.target_grid()
    frames = S.absent(3, "start") + S.calibration(40, 0.0, 0.17)
    frames += S.move(t["T2"] + [0.024, -0.025, 0.0], t["T2"], 8, "approach", 0.056, 0.006)
    frames += S.hold(t["T2"], 14, "T2", 0.056, 0.006)
    seen = run_through(make(tmp_path / "sheet.db3", frames, scene=tuning_scene("four_0c960166", (555, 4, 231))),
                       "calibrate")
    settled = [(truth, obs) for truth, obs in seen if truth["label"] == "T2"][6:]
    mean = np.mean([obs.p_target for _, obs in settled], axis=0)
    off_mm = 1000 * (mean - settled[0][0]["p_target"])
    assert off_mm[1] < 1.0 and np.linalg.norm(off_mm) < 3.0, f"{off_mm} mm (+y: toward the border)"


def test_a_traced_circle_is_followed_without_the_lag_of_an_average(tmp_path):
    """Every frame of a circle (r 60 mm, 4 s) against the truth at that frame's time: a 5-frame moving
    average lagged 5 mm RMS here; the One Euro filter follows at the hand's speed."""
    frames = S.absent(3, "start") + S.calibration(30) + S.circle(S.target_grid()["T5"], 0.06, 120)
    seen = run_through(make(tmp_path / "circle.db3", frames), "calibrate")
    circle = [(truth, obs) for truth, obs in seen if truth["label"] == "circle"][6:]
    errors = [error_mm(obs.p_target, truth["p_target"]) for truth, obs in circle if obs.p_target is not None]
    assert len(errors) >= 0.95 * len(circle)
    assert np.sqrt(np.mean(np.square(errors))) < 3.5, f"RMS {np.sqrt(np.mean(np.square(errors))):.1f} mm"


def test_missing_and_corrupt_recordings_are_clear_errors(tmp_path):
    with pytest.raises(CameraError, match="does not exist"):
        RealSenseSource(SourceConfig(path=tmp_path / "nope.db3"), FilterConfig()).open()
    corrupt = tmp_path / "corrupt.db3"
    corrupt.write_bytes(b"SQLite format 3\x00" + b"\x17" * 5000)
    with pytest.raises(CameraError, match="cannot open recording"):
        RealSenseSource(SourceConfig(path=corrupt), FilterConfig()).open()


def test_a_fingertip_leaving_the_image_is_lost_not_tracked(tmp_path):
    """MediaPipe goes on placing the landmarks of a finger that left the image (confidently): such a point
    must never reach the teaching service as tracked or predicted."""
    from testbed.vision import scenarios as S
    from testbed.vision.recordings import leaving_frames, tip_in_view

    recording = make(tmp_path / "leaving.db3", leaving_frames(S.target_grid()))
    source = RealSenseSource(SourceConfig(path=recording.path, real_time=False), FilterConfig())
    source.open()
    tracker = hand_tracker(TrackingConfig())
    pipeline = FingertipPipeline(source.intrinsics, tracker, MARKER, TrackingConfig(), FingerProfile(user="t"))
    seen = [(recording.frame(f.number), pipeline.process(f)) for f in source.frames()]
    source.close()
    tracker.close()
    held = [obs for truth, obs in seen if truth["label"] == "held"]
    assert sum(obs.tracking is TrackingState.tracked for obs in held) >= 10, "in view it is tracked"
    border = TrackingConfig().border_px
    out_of_view = [obs for truth, obs in seen if not tip_in_view(recording.truth, truth["p_target"], border)]
    assert len(out_of_view) >= 15
    assert all(obs.tracking is TrackingState.lost and obs.p_target is None for obs in out_of_view)
    published = [(truth, obs) for truth, obs in seen if obs.p_target is not None]
    worst = max(error_mm(obs.p_target, truth["p_target"]) for truth, obs in published)
    # the points a finger out of the image gave were 137-213 mm off; leaving at 0.4 m/s, a moving average
    # lagged ~30 mm behind the finger
    assert worst < 12, f"a published point {worst:.0f} mm from the fingertip"


def test_a_camera_bumped_after_the_average_settled_gets_the_new_target_frame(tmp_path):
    """Once the marker's pose is averaged, a re-check that finds the corners where they were confirms it
    without a new view; a camera bumped to another pose must still replace the average with the new pose."""
    from services.vision.marker import MarkerEstimator

    first = make(tmp_path / "before.db3", S.absent(60, "empty"), scene=unseen_scene(0))
    second = make(tmp_path / "after.db3", S.absent(80, "empty"), scene=unseen_scene(1))  # another camera pose
    truths = []
    for rec in (first, second):
        X = rec.truth["X_target_color"]
        truths.append(poses.inverse(poses.pose(X["translation"], X["rotvec"])))
    assert poses.difference(*truths)[0] > 0.01, "the two cells' cameras differ by centimetres"
    estimator, stamp, seen = None, 0.0, []
    for rec in (first, second):
        source = RealSenseSource(SourceConfig(path=rec.path, real_time=False), FilterConfig())
        source.open()
        estimator = estimator or MarkerEstimator(MARKER, source.intrinsics)
        for frame in source.frames():
            stamp += 1 / 30
            frame.stamp_s = stamp  # one camera's clock across the bump
            seen.append((rec is second, estimator.update(frame).X_camera_target))
        source.close()
    settled_before = [X for after, X in seen if not after][-1]
    assert poses.difference(settled_before, truths[0])[0] < 2e-3
    final = seen[-1][1]
    assert final is not None and poses.difference(final, truths[1])[0] < 2e-3, "the new pose replaced the old"


def test_a_frame_that_took_another_edge_for_the_apex_is_outvoted():
    offsets = ApexOffsets(frames=5, default=0.4)  # the default is 9: 5 keeps the example short
    assert offsets.update(None) == 0.4  # no edge and no earlier frame: placed from the landmark
    # held still: the tip's edge at 0.42 lengths beyond landmark 8; two frames took the marker's, farther on
    used = [offsets.update(m) for m in (0.42, 0.43, 0.95, 0.41, 0.97, 0.42)]
    assert max(used[2:]) <= 0.43
    assert offsets.update(None) == pytest.approx(0.43)  # a frame without an edge keeps the finger's
    offsets.reset()
    assert offsets.update(0.7) == 0.7  # after the hand was lost: its own again
