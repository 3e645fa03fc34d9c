"""Synthetic recordings: a rendered scene written as a real .db3 through the SDK's recorder, with the
ground truth (the annotated fingertip apex in the marker frame, every frame) beside it."""

from __future__ import annotations

import json
import sqlite3
from contextlib import closing
from dataclasses import asdict
from pathlib import Path

import numpy as np

from services.vision.recording import RecordingWriter
from shared import poses
from testbed.vision import scenarios as S
from testbed.vision.synthetic import FrameSpec, Scene

RENDERER = 2  # bumped when rendered recordings change (2: D415 colour at 848x480, finger thickness, pitch)


def truth_path(recording: Path) -> Path:
    return recording.with_suffix(".truth.json")


def is_current(recording: Path) -> bool:
    """A cached recording made by this renderer (an older one is made again)."""
    truth = truth_path(recording)
    if not (recording.exists() and truth.exists()):
        return False
    meta = json.loads(truth.read_text())
    return meta.get("renderer") == RENDERER and meta.get("paced_fps") is not None


def tip_in_view(meta: dict, p_target, border_px: float = 0.0) -> bool:
    """Whether the fingertip at p_target (marker frame) projects into the colour image of a recording whose
    ground truth is `meta`, at least border_px from its edge."""
    X = meta["X_target_color"]
    X_color_target = poses.inverse(poses.pose(X["translation"], X["rotvec"]))
    c = meta["color"]
    x, y, z = (X_color_target @ np.append(np.asarray(p_target, float), 1.0))[:3]
    u, v = c["fx"] * x / z + c["cx"], c["fy"] * y / z + c["cy"]
    return border_px <= u <= c["width"] - 1 - border_px and border_px <= v <= c["height"] - 1 - border_px


def leaving_frames(grid: dict) -> list[FrameSpec]:
    """Held at T5, then the finger slides off the top of the image and stays out."""
    outside = np.array([0.0, 0.30, S.FINGER_HEIGHT_M])
    return S.hold(grid["T5"], 12, "held") + S.move(grid["T5"], outside, 30, "leaving") + S.hold(outside, 10, "outside")


def write_synthetic(path: Path, scene: Scene, frames: list[FrameSpec]) -> Path:
    """Render `frames` into a .db3 recording at `path`; returns the ground-truth file written beside it.

    The recorder stores the wall time each frame arrived, and real-time playback follows it, so the
    recording is re-timed to the camera's rate (`retime`): as rendered it would play at the render's pace,
    which follows the machine's load (a task recording rendered on an idle machine played at 73 frames/s,
    and the vision service used 1.3-1.7 cores to keep up)."""
    path = Path(path)
    cam = scene.camera
    truth = []
    with RecordingWriter(path, cam.color, cam.depth, cam.X_color_depth, cam.depth_units_m, cam.fps) as writer:
        for number, spec in enumerate(frames, start=1):
            color, depth = scene.render(spec)
            writer.write(number, color, depth)
            truth.append({
                "frame_number": number, "label": spec.label, "marker_visible": spec.marker_visible,
                "hand_visible": spec.hand is not None,
                "p_target": None if spec.hand is None else np.asarray(spec.hand.p_target, float).round(6).tolist(),
                "finger_dir_target": None if spec.hand is None else scene.finger_direction(spec.hand).round(6).tolist(),
            })
    meta = {
        "recording": path.name, "renderer": RENDERER, "seed": scene.seed, "hand": scene.hand.name,
        "X_target_color": {"translation": scene.X_target_color[:3, 3].tolist(),
                           "rotvec": poses.rotvec(scene.X_target_color).tolist()},
        "marker": asdict(scene.marker), "color": asdict(scene.camera.color), "depth": asdict(scene.camera.depth),
        "paced_fps": cam.fps, "frames": truth,
    }
    retime(path, cam.fps)
    out = truth_path(path)
    out.write_text(json.dumps(meta, indent=1))
    return out


def retime(path: Path, fps: float) -> None:
    """Give every frame of a recording the arrival time a camera at `fps` would have given it: frame k of each
    stream at k/fps (colour 1 µs after depth, as they arrive). A .db3 is a rosbag2 SQLite file; the frames'
    own hardware timestamps, which pair them, are in their data and stay as they are."""
    period_ns = round(1e9 / fps)
    with closing(sqlite3.connect(path)) as db, db:
        topics = dict(db.execute("SELECT id, name FROM topics").fetchall())
        for offset_ns, sensor in ((0, "/device_0/sensor_0/"), (1000, "/device_0/sensor_1/")):
            for topic_id, name in topics.items():
                if name.startswith(sensor) and "/image/" in name:
                    ids = [row[0] for row in db.execute("SELECT id FROM messages WHERE topic_id = ? ORDER BY id",
                                                         (topic_id,))]
                    db.executemany("UPDATE messages SET timestamp = ? WHERE id = ?",
                                   [(k * period_ns + offset_ns, i) for k, i in enumerate(ids)])
