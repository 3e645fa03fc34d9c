"""Recordings: synthetic .db3 files written through the SDK's recorder, their ground truth, and the
recorder command round-tripping a stream bit-exact."""

import json
import subprocess
import sys
import time

import numpy as np
import pyrealsense2 as rs

from services.vision.recording import read_raw, stream_geometry
from shared.camera.config import FilterConfig, SourceConfig
from shared.camera.source import RealSenseSource
from shared.config import REPO_ROOT
from testbed.vision import scenarios as S
from testbed.vision.synthetic import CameraModel
from tests.vision_support import make


def test_synthetic_recording_plays_back_with_the_device_geometry(tmp_path):
    rec = make(tmp_path / "short.db3", S.absent(2) + S.hold(S.target_grid()["T2"], 6, "T2"))
    geometry = stream_geometry(rec.path)
    model = CameraModel()
    assert geometry["color"] == model.color and geometry["depth"] == model.depth
    assert np.allclose(geometry["X_color_depth"][:3, 3], model.X_color_depth[:3, 3])
    assert abs(geometry["depth_units_m"] - 0.001) < 1e-9 and geometry["fps"] == 30
    frames = list(read_raw(rec.path))
    assert [f[0] for f in frames] == list(range(1, 9)), "every frameset, paired, in order"
    assert frames[0][2].shape == (model.color.height, model.color.width, 3) and frames[0][3].shape == (480, 848)
    hand_depth_mm = frames[-1][3][frames[-1][3] > 0]
    assert 650 < np.median(hand_depth_mm) < 800, "depth agrees with a table 0.72 m below the camera"
    truth = json.loads(rec.path.with_suffix(".truth.json").read_text())
    assert truth["frames"][5]["p_target"] == [0.0, -0.06, 0.012] and truth["frames"][0]["p_target"] is None


def frame_numbers(config: SourceConfig) -> list[int]:
    """The frame numbers the camera source gives, to the recording's end."""
    source = RealSenseSource(config, FilterConfig())
    source.open()
    try:
        return [frame.number for frame in source.frames()]
    finally:
        source.close()


def test_a_recording_played_late_is_waited_for_not_played_again_from_its_start(tmp_path):
    """A recording's next frame later than source.timeout_s (here always: 1 ms against 33 ms a frame) is late,
    not lost: every frame comes once, in order, and the recording ends."""
    rec = make(tmp_path / "late.db3", S.absent(8))
    assert frame_numbers(SourceConfig(path=rec.path, real_time=True, timeout_s=0.001)) == list(range(1, 9))


def test_a_recording_started_by_a_starved_process_plays_every_frame_once_from_its_first(tmp_path, monkeypatch):
    """Not in real time (the e2e cell's teaching camera): the process stalls for 0.3 s right after the
    pipeline starts, as a busy machine makes it. No frame may play at the recording's pace meanwhile and come
    again after (a taught task once saw 'frame 1 came after frame 3')."""

    class StarvedAtStart(rs.pipeline):
        def start(self, *args):
            profile = super().start(*args)
            time.sleep(0.3)
            return profile

    rec = make(tmp_path / "starved.db3", S.absent(20))
    monkeypatch.setattr(rs, "pipeline", StarvedAtStart)
    assert frame_numbers(SourceConfig(path=rec.path, real_time=False)) == list(range(1, 21))


def test_recorder_round_trips_a_stream_bit_exact(tmp_path):
    rec = make(tmp_path / "source.db3", S.move([0.0, -0.06, 0.012], [0.05, -0.1, 0.012], 10, "line"))
    copy = tmp_path / "copy.db3"
    done = subprocess.run([sys.executable, "-m", "services.vision.record", "copy", "--src", str(rec.path),
                           "--out", str(copy)], cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    original, again = list(read_raw(rec.path)), list(read_raw(copy))
    assert len(original) == len(again) == 10
    for (n1, t1, c1, d1), (n2, t2, c2, d2) in zip(original, again):
        assert (n1, t1) == (n2, t2)
        assert np.array_equal(c1, c2) and np.array_equal(d1, d2)
    assert stream_geometry(copy)["serial"] == stream_geometry(rec.path)["serial"]


def test_recorder_refuses_a_missing_source(tmp_path):
    done = subprocess.run([sys.executable, "-m", "services.vision.record", "copy", "--src", str(tmp_path / "x.db3"),
                           "--out", str(tmp_path / "y.db3")], cwd=REPO_ROOT, capture_output=True, text=True)
    assert done.returncode == 2 and "does not exist" in done.stderr


def test_a_synthetic_recording_is_stored_at_the_cameras_rate(tmp_path):
    """The recorder keeps the wall time each frame arrived, and real-time playback follows it: a rendered
    recording kept at the render's pace played at 73 frames/s on an idle machine (and at the load's pace on a
    busy one). Checked in the file, not by playing it: a busy machine delays the first frames, and playback
    then catches up."""
    import sqlite3
    from contextlib import closing

    rec = make(tmp_path / "paced.db3", S.absent(3) + S.hold(S.target_grid()["T2"], 9, "T2"))
    with closing(sqlite3.connect(rec.path)) as db:
        stored = db.execute("SELECT t.name, m.timestamp FROM messages m JOIN topics t ON t.id = m.topic_id "
                            "WHERE t.name LIKE '%/image/data%' ORDER BY m.id").fetchall()
    for stream in ("Depth", "Color"):
        arrivals_s = np.array([stamp for name, stamp in stored if stream in name]) / 1e9
        assert len(arrivals_s) == 12
        assert np.allclose(np.diff(arrivals_s), 1 / 30, atol=1e-6), f"{stream} frames stored at 30 frames/s"
    assert [f[0] for f in read_raw(rec.path)] == list(range(1, 13)), "and played back, every frame in order"
