"""Recordings: synthetic .db3 files written through the SDK's recorder, their ground truth, and the
recorder command round-tripping a stream bit-exact."""

import json
import subprocess
import sys

import numpy as np

from services.vision.recording import read_raw, stream_geometry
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
