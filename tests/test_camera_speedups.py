"""The shortcuts that make a frame fit the camera's period, each against the library it replaces: depth
aligned where it is read against rs.align on the whole image, and the landmark model followed on LiteRT
against MediaPipe's own VIDEO mode; and what the camera loop keeps out of the garbage collector's way."""

import gc
import threading

import numpy as np
import pyrealsense2 as rs
import pytest

from shared.camera.align import AlignedDepth, DepthToColor, UnsupportedDistortion
from shared.camera.config import FilterConfig, SourceConfig, TrackingConfig
from shared.camera.hands import INDEX_DIP, INDEX_TIP, LandmarkModelTracker, MediaPipeHandTracker
from shared.camera.loop import CameraLoop
from shared.camera.postprocess import FilteredDepth
from shared.camera.source import RealSenseSource
from testbed.vision import scenarios as S
from tests.vision_support import make


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    t = S.target_grid()
    frames = (S.absent(2, "start") + S.move(t["T1"], t["T9"], 25, "across") + S.hold(t["T9"], 5, "T9")
              + S.move(t["T9"], t["T3"], 20, "back"))
    return make(tmp_path_factory.mktemp("speedups") / "moving.db3", frames)


def _framesets(path, count=None):
    """The recording's framesets after the depth post-processing the source uses."""
    source = RealSenseSource(SourceConfig(path=path, real_time=False), FilterConfig())
    source.open()
    out = []
    while count is None or len(out) < count:
        ok, frames = source.pipeline.try_wait_for_frames(5000)
        if not ok:
            break
        processed = source.post.process(frames)
        processed.keep()
        out.append(processed)
    return source, out


def _mapping(frames, depth_scale):
    depth = frames.get_depth_frame().get_profile().as_video_stream_profile()
    color = frames.get_color_frame().get_profile().as_video_stream_profile()
    return DepthToColor(depth.get_intrinsics(), color.get_intrinsics(), depth.get_extrinsics_to(color), depth_scale)


def test_depth_read_where_needed_is_what_rs_align_gives(recording):
    source, framesets = _framesets(recording.path, 12)
    align = rs.align(rs.stream.color)
    rng = np.random.default_rng(3)
    for frames in framesets:
        expected = np.asanyarray(align.process(frames).get_depth_frame().get_data()).copy()
        depth = AlignedDepth(np.array(frames.get_depth_frame().get_data()), _mapping(frames, source.depth_scale))
        h, w = depth.shape
        assert (h, w) == expected.shape
        for _ in range(6):  # boxes, then scattered pixels, in any order: each read fills what it needs
            x0, y0 = int(rng.integers(0, w - 40)), int(rng.integers(0, h - 40))
            x1, y1 = x0 + int(rng.integers(1, 120)), y0 + int(rng.integers(1, 120))
            np.testing.assert_array_equal(depth[y0:y1, x0:x1], expected[y0:y1, x0:x1])
            rows, cols = rng.integers(0, h, 50), rng.integers(0, w, 50)
            np.testing.assert_array_equal(depth[rows, cols], expected[rows, cols])
        np.testing.assert_array_equal(depth[:, :], expected)
        assert np.count_nonzero(expected) > 0.5 * expected.size
    source.pipeline.stop()


def _sdk_filtered(path, count, decimation, hole_filling):
    """(raw depth, what the SDK's decimation and hole filling make of it) for each frame of a recording."""
    source = RealSenseSource(SourceConfig(path=path, real_time=False),
                             FilterConfig(decimation=decimation, hole_filling=hole_filling))
    source.open()
    out = []
    for _ in range(count):
        ok, frames = source.pipeline.try_wait_for_frames(5000)
        assert ok
        raw = np.asanyarray(frames.get_depth_frame().get_data()).copy()
        out.append((raw, np.asanyarray(source.post.process(frames).get_depth_frame().get_data()).copy()))
    source.pipeline.stop()
    return out


@pytest.fixture(scope="module")
def holes(tmp_path_factory):
    """Depth with holes of every kind: scattered, nearly all, a band at each edge, a frame with none valid."""
    from services.vision.recording import RecordingWriter
    from shared.camera.geometry import Intrinsics

    rng = np.random.default_rng(11)
    size = Intrinsics(848, 480, 615.0, 615.0, 424.0, 240.0)
    path = tmp_path_factory.mktemp("holes") / "holes.db3"
    with RecordingWriter(path, size, size, np.eye(4), 0.001, 30) as writer:
        for k in range(8):
            depth = rng.integers(600, 900, (480, 848)).astype(np.uint16)
            depth[rng.random(depth.shape) < [0.02, 0.2, 0.5, 0.9][k % 4]] = 0
            if k % 3 == 0:
                depth[:, :40] = 0  # a D415's invalid band at the left
            if k % 3 == 1:
                depth[:6], depth[-4:], depth[:, -10:] = 0, 0, 0
            if k == 5:
                depth[:] = 0
            writer.write(k + 1, np.zeros((480, 848, 3), np.uint8), depth)
    return path


@pytest.mark.parametrize("decimation,hole_filling", [(2, True), (2, False), (1, True)])
def test_depth_filtered_row_by_row_is_what_the_sdk_gives(holes, decimation, hole_filling):
    rng = np.random.default_rng(5)
    for raw, expected in _sdk_filtered(holes, 8, decimation, hole_filling):
        depth = FilteredDepth(raw, decimation, hole_filling)
        h, w = depth.shape
        assert (h, w) == expected.shape
        for _ in range(8):  # boxes in any order, rows above or below those already filled
            x0, y0 = int(rng.integers(0, w - 10)), int(rng.integers(0, h - 10))
            x1, y1 = x0 + int(rng.integers(1, 80)), y0 + int(rng.integers(1, 60))
            np.testing.assert_array_equal(depth[y0:y1, x0:x1], expected[y0:y1, x0:x1])
        np.testing.assert_array_equal(np.asarray(depth), expected)


def test_the_source_reads_the_same_depth_as_the_sdk_would_give(recording):
    """The source's frames (filtered and aligned where read) against the SDK's blocks and rs.align."""
    source, framesets = _framesets(recording.path, 8)
    align = rs.align(rs.stream.color)
    expected = [np.asanyarray(align.process(f).get_depth_frame().get_data()).copy() for f in framesets]
    source.pipeline.stop()
    mine = RealSenseSource(SourceConfig(path=recording.path, real_time=False), FilterConfig())
    assert mine.filters.decimation == 2 and mine.filters.hole_filling  # the defaults: filtered by rows
    for frame, want in zip(mine.frames(), expected):
        tip = np.nonzero(want)[0].mean().astype(int)
        np.testing.assert_array_equal(frame.depth[tip - 30:tip + 30, 100:700], want[tip - 30:tip + 30, 100:700])
        np.testing.assert_array_equal(frame.depth[:, :], want)
        assert frame.filter_s > 0
    mine.close()


def test_what_the_camera_loop_opened_with_is_never_walked_by_a_collection_during_frames(recording):
    """A full collection walks every object the collector tracks (a 55-82 ms stall once the models are
    loaded): the loop freezes what exists once the source is open, so the frames' collections skip it."""
    opened, seen, done = [], [], threading.Event()

    def on_open(source):
        opened.append({"pipeline made at open": [source]})  # a container: tracked by the collector

    def on_frame(source, frame):
        if not seen:
            tracked = gc.get_objects()  # every generation the collector walks; frozen objects are not in it
            seen.append(any(o is opened[0] for o in tracked))
            loop.stopping.set()
            done.set()

    loop = CameraLoop(lambda: RealSenseSource(SourceConfig(path=recording.path, real_time=False), FilterConfig()),
                      1.0, lambda state, detail: None, on_frame, on_open)
    try:
        loop.start()
        assert done.wait(30), "no frame from the recording"
        loop.stop()
        assert seen == [False], "what the loop opened with is still walked by full collections"
    finally:
        gc.unfreeze()  # the rest of the test process collects as usual


def test_a_lens_the_mapping_does_not_model_is_refused():
    depth, color = rs.intrinsics(), rs.intrinsics()
    for i in (depth, color):
        i.width, i.height, i.fx, i.fy, i.ppx, i.ppy = 424, 240, 210.0, 210.0, 212.0, 120.0
        i.model, i.coeffs = rs.distortion.brown_conrady, [0.0] * 5
    color.coeffs = [0.1, 0.0, 0.0, 0.0, 0.0]
    with pytest.raises(UnsupportedDistortion):
        DepthToColor(depth, color, rs.extrinsics(), 0.001)


def test_the_followed_landmarks_are_mediapipes(recording):
    """Frame by frame, MediaPipe in VIDEO mode and the LiteRT tracker see the same hand, and neither finds
    one that the other does not, except that the LiteRT tracker reports a hand from the frame after the one
    its palm was found in (a palm and its landmarks in one frame take longer than a camera period). Where
    the hand is found (each tracker's palm detector), the landmarks lie within a few pixels of MediaPipe's
    (measured: 1.5 px); followed, they come within a fraction of a pixel in a few frames (measured: 0.9,
    0.7, 0.3, 0.2 px, then under 0.1) and stay there while the hand moves across the table."""
    cfg = TrackingConfig()
    reference = MediaPipeHandTracker(cfg.model_path, cfg.min_detection_confidence, cfg.min_tracking_confidence)
    followed = LandmarkModelTracker(cfg.model_path, cfg.min_detection_confidence, cfg.min_tracking_confidence)
    source = RealSenseSource(SourceConfig(path=recording.path, real_time=False), FilterConfig())
    tips, compared, since_found, first_frames = [], 0, 0, 0
    for frame in source.frames():
        stamp_ms = int(frame.stamp_s * 1000)
        a, b = reference.detect(frame.color, stamp_ms), followed.detect(frame.color, stamp_ms)
        since_found = since_found + 1 if a is not None else 0
        if since_found == 1:  # the palm is found in this frame: its hand is reported in the next
            assert b is None, f"frame {frame.number}: landmarks in the frame the palm was found in"
            first_frames += 1
            continue
        assert (a is None) == (b is None), f"frame {frame.number}: found by one tracker only"
        if a is not None:
            compared += 1
            np.testing.assert_allclose(b.pixels, a.pixels, atol=3.0 if since_found <= 4 else 0.5)
            assert abs(a.score - b.score) < 0.02
            tips.append(b.pixels[INDEX_TIP])
    source.close()
    reference.close()
    followed.close()
    assert compared >= 45 and first_frames >= 1
    assert np.ptp(np.array(tips), axis=0).max() > 80, "the hand moved across the image"


def test_the_lite_landmark_model_follows_the_same_hand(recording):
    """The lite model (an option: 6 ms against 11) finds the hand on the same frames as MediaPipe (from the
    frame after its palm's, as the full one) and puts the index fingertip and its joint within a few pixels
    of it; the apex is then found from the image."""
    cfg = TrackingConfig(landmark_model="lite")
    reference = MediaPipeHandTracker(cfg.model_path, cfg.min_detection_confidence, cfg.min_tracking_confidence)
    lite = LandmarkModelTracker(cfg.model_path, cfg.min_detection_confidence, cfg.min_tracking_confidence,
                                model="lite")
    source = RealSenseSource(SourceConfig(path=recording.path, real_time=False), FilterConfig())
    offsets, since_found = [], 0
    for frame in source.frames():
        stamp_ms = int(frame.stamp_s * 1000)
        a, b = reference.detect(frame.color, stamp_ms), lite.detect(frame.color, stamp_ms)
        since_found = since_found + 1 if a is not None else 0
        if since_found == 1:  # the palm's frame: its hand comes in the next
            continue
        assert (a is None) == (b is None), f"frame {frame.number}: found by one tracker only"
        if a is not None:
            offsets.append(np.linalg.norm(b.pixels[[INDEX_DIP, INDEX_TIP]] - a.pixels[[INDEX_DIP, INDEX_TIP]], axis=1))
    source.close()
    reference.close()
    lite.close()
    offsets = np.array(offsets)
    # measured: median 0.9 px, max 1.7 px
    assert len(offsets) >= 45 and np.median(offsets) < 1.5 and offsets.max() < 3.0, (np.median(offsets), offsets.max())


def test_a_bundle_without_the_lite_model_is_rebuilt_or_refused(tmp_path):
    import zipfile

    from shared.camera import hand_model
    from shared.camera.hands import TrackerError

    old = tmp_path / "old.task"
    with zipfile.ZipFile(TrackingConfig().model_path) as src, zipfile.ZipFile(old, "w") as dst:
        for name in ("hand_detector.tflite", "hand_landmarks_detector.tflite"):
            dst.writestr(name, src.read(name))
    assert not hand_model.complete(old)  # setup rebuilds it
    assert hand_model.complete(TrackingConfig().model_path)
    with pytest.raises(TrackerError, match="make setup"):
        LandmarkModelTracker(old, model="lite")
