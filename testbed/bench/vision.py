"""Vision benchmark (make bench-vision): per-stage time and end-to-end latency on this 2-core machine, and
accuracy against the ground truth of synthetic recordings, in the design's terms (its Tables 1 and 2).

- pointing: nine targets T1..T9, each pointed at 10 times (hand brought in from a random nearby spot,
  held still); a "take" is the mean of the settled frames, as the teaching service averages a point.
- static precision: sigma x, y, z of the settled frames of each pointing.
- circle and line: deviation of every tracked frame from the true path, and of every frame from the truth
  at that frame's time (lag counts).

The `vision.*` figures without a prefix are from the default scene and a hand crop the pipeline was tuned
on; the `vision.unseen_*` figures are from the crops never used for tuning, each in a cell drawn at random
(camera height and tilt, table, light, hand size, left or right, finger pitch: testbed/vision/variety.py),
after the calibration a user does (the fingertip held on the middle of the marker's near edge).
"""

from __future__ import annotations

import itertools
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from services.vision.calibration import Calibrator, FingerProfile
from services.vision.config import MarkerConfig, VisionSettings
from services.vision.pipeline import FingertipPipeline
from shared.camera.config import FilterConfig, SourceConfig
from shared.camera.hands import hand_tracker
from shared.camera.loop import spare_frames_full_collections
from shared.camera.source import RealSenseSource
from shared.config import load_settings
from shared.messages import TrackingState
from shared.runner import set_nice
from testbed.bench import Metric, percentile
from testbed.vision import scenarios as S
from testbed.vision.make_recording import DEFAULT_HAND, scene
from testbed.vision.recordings import leaving_frames, tip_in_view, write_synthetic
from testbed.vision.synthetic import HandCrop, Scene
from testbed.vision.variety import evaluation_hands, varied_scene

POINTINGS = 10
HOLD, APPROACH, SETTLE = 14, 8, 6
PERIOD_MS = 1000 / 30
TRACKING = load_settings(VisionSettings).tracking  # what the service runs: config/vision.yaml
MAX_PITCH_RAD = 0.35  # a finger pointing down toward the table by up to 20°


def _run(path: Path, tracker, profile: FingerProfile, filters: FilterConfig, calibrate: bool = False):
    truth = json.loads(path.with_suffix(".truth.json").read_text())["frames"]
    source = RealSenseSource(SourceConfig(path=path, real_time=False), filters)
    source.open()
    pipeline = FingertipPipeline(source.intrinsics, tracker, MarkerConfig(), TRACKING, profile)
    calibrator = Calibrator(profile.user, S.CALIBRATION_REFERENCE, 10)
    spare_frames_full_collections()  # as the service's camera loop does once its pipeline is made
    rows = []
    for frame in _read_ahead(source.frames()):
        t0 = time.perf_counter()
        obs = pipeline.process(frame)
        obs.timings_ms["total"] = (time.perf_counter() - t0) * 1000
        label = truth[frame.number - 1]["label"]
        if (calibrate and label == "calibrate" and obs.tracking is TrackingState.tracked
                and obs.p_target_raw is not None):
            calibrator.add(obs.p_target_raw, obs.direction_target, obs.p_target_camera)
        rows.append((truth[frame.number - 1], obs, time.perf_counter() - t0))
    source.close()
    return rows, (calibrator.finish() if calibrate else profile)


def _read_ahead(frames, batch: int = 30):
    """The recording's frames a second at a time, then processed: reading a recording costs 13 ms of CPU a
    frame (a camera's frames cost next to nothing), and a reader running beside the pipeline would be
    measured as the pipeline's time. librealsense goes on decoding the next frames in its own threads for a
    while after a batch is read (measured: the first frame of a batch 4-5 ms slower): a batch is processed
    once they have gone idle."""
    frames = iter(frames)
    while chunk := list(itertools.islice(frames, batch)):
        _until_other_threads_idle()
        yield from chunk


def _until_other_threads_idle(poll_s: float = 0.005, idle_cpu_s: float = 0.0005, limit_s: float = 2.0) -> None:
    """Until the process's other threads use less than `idle_cpu_s` of CPU in a `poll_s` (or `limit_s` ends)."""
    def others() -> float:
        return time.process_time() - time.thread_time()

    last, ends = others(), time.monotonic() + limit_s
    while time.monotonic() < ends:
        time.sleep(poll_s)
        now = others()
        if now - last < idle_cpu_s:
            return
        last = now


def _pointing_frames(rng, takes: list[tuple[str, int]], max_pitch: float = 0.0) -> list:
    grid = S.target_grid()
    frames = S.absent(3, "start")
    for name, k in takes:
        p = grid[name]
        start = p + np.r_[rng.uniform(-0.04, 0.04, 2), 0.0]
        yaw, pitch = rng.uniform(-0.25, 0.25), rng.uniform(0.0, max_pitch)
        frames += S.move(start, p, APPROACH, "approach", yaw, pitch) + S.hold(p, HOLD, f"{name}#{k}", yaw, pitch)
    return frames


def _accuracy(sc: Scene, tracker, rng, tmp: Path, takes: list[tuple[str, int]], filters: FilterConfig,
              max_pitch: float = 0.0, circle_radius: float = 0.05) -> dict:
    """Calibrate as a user does, point at the given takes, trace a circle: errors against the truth."""
    tag = sc.hand.name
    write_synthetic(tmp / f"{tag}_cal.db3", sc, S.absent(3, "start") + S.calibration(40, 0.0, 0.5 * max_pitch))
    _, profile = _run(tmp / f"{tag}_cal.db3", tracker, FingerProfile(user="bench"), filters, calibrate=True)
    write_synthetic(tmp / f"{tag}_points.db3", sc, _pointing_frames(rng, takes, max_pitch))
    rows, _ = _run(tmp / f"{tag}_points.db3", tracker, profile, filters)
    out = {"takes": {}, "sigmas": {}, "missed": 0, "timings": [o.timings_ms for _, o, _ in rows], "profile": profile}
    for name, k in takes:
        settled = [(t, o) for t, o, _ in rows if t["label"] == f"{name}#{k}"][SETTLE:]
        pts = np.array([o.p_target for _, o in settled if o.p_target is not None])
        if len(pts) < 3:
            out["missed"] += 1
            continue
        truth = np.array(settled[0][0]["p_target"])
        out["takes"].setdefault(name, []).append(np.linalg.norm(pts.mean(axis=0) - truth) * 1000)
        out["sigmas"].setdefault(name, []).append(pts.std(axis=0) * 1000)
    frames = S.absent(3, "start") + S.circle(S.target_grid()["T5"], circle_radius, 120, "circle")
    write_synthetic(tmp / f"{tag}_circle.db3", sc, frames)
    rows_circle, _ = _run(tmp / f"{tag}_circle.db3", tracker, profile, filters)
    out["timings"] += [o.timings_ms for _, o, _ in rows_circle]
    out["circle_rows"], out["circle_frames"] = rows_circle, frames
    # every frame against the truth at that frame's time: lag counts
    out["circle_frame_err"] = [np.linalg.norm(np.subtract(o.p_target, t_["p_target"])) * 1000
                               for t_, o, _ in rows_circle[3 + SETTLE:] if o.p_target is not None]
    out["circle_lost"] = sum(o.p_target is None for _, o, _ in rows_circle[3 + SETTLE:])
    return out


def _unseen(tracker, filters: FilterConfig, tmp: Path) -> dict:
    """T1..T9 x POINTINGS takes spread over the crops never used for tuning, each crop in a cell of its own."""
    crops = evaluation_hands(HandCrop.load_all())
    names = list(S.target_grid())
    per_crop: dict[int, list] = {}
    for i, name in enumerate(names):
        for k in range(POINTINGS):
            per_crop.setdefault((i + k) % len(crops), []).append((name, k))
    merged = {"takes": {}, "sigmas": {}, "missed": 0, "timings": [], "circle_frame_err": [], "circle_lost": 0}
    for index, crop in enumerate(crops):
        rng = np.random.default_rng((7041, index))  # each cell its own draw: reproducible one by one
        sc = varied_scene(crop, rng, seed=100 + index)
        r = _accuracy(sc, tracker, rng, tmp, per_crop[index], filters, MAX_PITCH_RAD, circle_radius=0.06)
        errors = [e for v in r["takes"].values() for e in v]
        print(f"  unseen {sc.hand.name}: {len(errors)} takes, mean {np.mean(errors):.2f} max {np.max(errors):.2f} mm,"
              f" circle frame rms {np.sqrt(np.mean(np.square(r['circle_frame_err']))):.2f} mm"
              f" ({r['circle_lost']} lost)" if errors else f"  unseen {sc.hand.name}: no take")
        for key in ("takes", "sigmas"):
            for name, values in r[key].items():
                merged[key].setdefault(name, []).extend(values)
        for key in ("missed", "circle_lost"):
            merged[key] += r[key]
        merged["timings"] += r["timings"]
        merged["circle_frame_err"] += r["circle_frame_err"]
    return merged


def _path_deviation_mm(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance of each point to a densely sampled true path."""
    d = np.linalg.norm(points[:, None, :] - path[None, :, :], axis=2)
    return d.min(axis=1) * 1000


def _e2e_ms(recording: Path, profiles: Path) -> list[float]:
    """Frame arrival → fingertip message received from the real broker, through the service itself."""
    import threading

    from services.vision.config import VisionSettings
    from services.vision.handlers import VisionService
    from shared import topics
    from shared.bus import Bus
    from shared.config import load_settings
    from shared.messages import CameraState
    from testbed.harness import LocalBroker, bus_settings

    latencies: list[float] = []
    ended = threading.Event()
    with tempfile.TemporaryDirectory() as tmp, LocalBroker.on_free_ports(Path(tmp)) as broker:
        listener = Bus(bus_settings(broker.files), "cell1", "cli", persistent=False)
        listener.subscribe(topics.FINGERTIP, lambda m, t: latencies.append(
            (m.latency_s + max(time.time() - m.header.stamp, 0.0)) * 1000), publisher="vision")
        listener.subscribe(topics.CAMERA, lambda m, t: m.state is CameraState.ended and ended.set(),
                           publisher="vision")
        listener.start(wait_s=10)
        settings = load_settings(VisionSettings, source={"path": recording, "real_time": False},
                                 calibration={"profiles_dir": profiles})
        bus = Bus(bus_settings(broker.files), "cell1", "vision", persistent=False)
        service = VisionService(settings, bus)
        service.start()
        bus.start(wait_s=10)
        ended.wait(300)
        service.stop()
        bus.close()
        listener.close(publish_offline=False)
    return latencies


def run() -> list[Metric]:
    """At the scheduling priority the vision service runs at (its `nice`), as the benchmark stands in for it."""
    before = os.getpriority(os.PRIO_PROCESS, 0)
    nice = load_settings(VisionSettings).nice
    why = set_nice(nice) if nice is not None else None
    print(f"  at nice {os.getpriority(os.PRIO_PROCESS, 0)}, as the vision service runs" + (f" ({why})" if why else ""))
    try:
        return _measure()
    finally:
        set_nice(before)


def _measure() -> list[Metric]:
    rng = np.random.default_rng(2024)
    filters = FilterConfig()
    tracker = hand_tracker(TRACKING)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sc = scene(DEFAULT_HAND, seed=31)
        takes = [(name, k) for name in S.target_grid() for k in range(POINTINGS)]
        seen = _accuracy(sc, tracker, rng, tmp, takes, filters)
        for k, v in sorted(seen["takes"].items()):
            sig = np.mean(seen["sigmas"][k], axis=0)
            print(f"  {k}: deviation {np.mean(v):.2f} ± {np.std(v):.2f} mm over {len(v)} takes; "
                  f"sigma x {sig[0]:.2f} y {sig[1]:.2f} z {sig[2]:.2f} mm")
        timings = list(seen["timings"])
        shapes = {}
        t = S.target_grid()
        line_frames = S.absent(3, "start") + S.move(t["T1"], t["T9"], 90, "line")
        write_synthetic(tmp / "line.db3", sc, line_frames)
        for name, rows_shape, frames in (("circle", seen["circle_rows"], seen["circle_frames"]),
                                         ("line", None, line_frames)):
            if rows_shape is None:
                rows_shape, _ = _run(tmp / f"{name}.db3", tracker, seen["profile"], filters)
                timings += [o.timings_ms for _, o, _ in rows_shape]
            true_path = np.array([f.hand.p_target for f in frames if f.hand is not None])
            dense = np.concatenate([np.linspace(a, b, 20, endpoint=False)
                                    for a, b in zip(true_path[:-1], true_path[1:])])
            pts = np.array([o.p_target for t_, o, _ in rows_shape[3 + SETTLE:] if o.p_target is not None])
            dev = _path_deviation_mm(pts, dense)
            shapes[name] = (float(np.sqrt(np.mean(dev**2))), float(dev.max()), len(pts))
        write_synthetic(tmp / "leaving.db3", sc, leaving_frames(t))
        rows_leaving, _ = _run(tmp / "leaving.db3", tracker, seen["profile"], filters)
        meta = json.loads((tmp / "leaving.truth.json").read_text())
        out_of_view_tracked = sum(o.tracking is not TrackingState.lost for t_, o, _ in rows_leaving
                                  if not tip_in_view(meta, t_["p_target"]))
        unseen = _unseen(tracker, filters, tmp)
        timings += unseen["timings"]
        tracker.close()
        e2e = _e2e_ms(tmp / f"{sc.hand.name}_circle.db3", tmp / "profiles")

    stage = {k: percentile([t[k] for t in timings if k in t], 95) for k in ("filters", "marker", "landmarks",
                                                                              "geometry", "total")}
    print("  per-stage p95 (ms): " + ", ".join(f"{k} {v:.1f}" for k, v in stage.items()))
    totals = [t["total"] for t in timings]
    metrics = [
        Metric("vision.frame_p50_ms", percentile(totals, 50), "ms"),
        Metric("vision.frame_p95_ms", stage["total"], "ms", "<= 20"),
        Metric("vision.frames_over_period_fraction", float(np.mean(np.array(totals) > PERIOD_MS)), "", "<= 0"),
        Metric("vision.e2e_p50_ms", percentile(e2e, 50), "ms"),
        Metric("vision.e2e_p95_ms", percentile(e2e, 95), "ms"),
        Metric("vision.stage_filters_p95_ms", stage["filters"], "ms"),
        Metric("vision.stage_marker_p95_ms", stage["marker"], "ms"),
        Metric("vision.stage_landmarks_p95_ms", stage["landmarks"], "ms"),
    ]
    metrics += _pointing_metrics("vision.", seen)
    metrics += [
        Metric("vision.circle_rms_mm", shapes["circle"][0], "mm"),
        Metric("vision.circle_max_mm", shapes["circle"][1], "mm"),
        Metric("vision.circle_frame_rms_mm", _rms(seen["circle_frame_err"]), "mm"),
        Metric("vision.out_of_view_tracked_frames", float(out_of_view_tracked), "frames", "<= 0"),
        Metric("vision.line_rms_mm", shapes["line"][0], "mm"),
        Metric("vision.line_max_mm", shapes["line"][1], "mm"),
    ]
    metrics += _pointing_metrics("vision.unseen_", unseen)
    metrics += [
        Metric("vision.unseen_pointing_max_mm", max(e for v in unseen["takes"].values() for e in v), "mm", "<= 4"),
        Metric("vision.unseen_circle_frame_rms_mm", _rms(unseen["circle_frame_err"]), "mm", "<= 2"),
        Metric("vision.unseen_circle_lost_frames", float(unseen["circle_lost"]), "frames"),
    ]
    return metrics


def _rms(values) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if len(values) else float("nan")


def _pointing_metrics(prefix: str, r: dict) -> list[Metric]:
    means = [np.mean(v) for v in r["takes"].values()]
    return [
        Metric(f"{prefix}pointing_mean_mm", float(np.mean(means)), "mm", "<= 1.5"),
        Metric(f"{prefix}pointing_sigma_mm", float(np.mean([np.std(v) for v in r["takes"].values()])), "mm"),
        Metric(f"{prefix}pointing_missed", float(r["missed"]), "takes"),
        Metric(f"{prefix}static_sigma_max_mm", max(float(np.max(np.mean(v, axis=0))) for v in r["sigmas"].values()),
               "mm", "<= 0.5"),
    ]
