"""make bench-teleop: the teleoperation with the real processes on a recording the code was not tuned on
(another hand and seed than the tests, a circle instead of the tests' square).

teleop.hand_to_command_p95_ms   camera frame arrival (vision_teleop) → robot command received from the broker
teleop.camera_p95_ms, teleop.palm_to_command_p95_ms   the same in two: the camera service, then teleop + broker
teleop.tracking_rms_mm          position law: executed TCP path vs gain × the mapped true hand path, both ways
                                (each executed TCP to the expected path, each expected point to the executed
                                path: a robot that stops short scores the part it did not go)
teleop.stop_after_loss_ms       the hand leaves the view while moving → TCP speed below 1 mm/s
teleop.still_drift_mm           TCP displacement over 10 s of a still, locked hand
teleop.rate_*                   the same for the rate law, which is not the default: it cannot follow a path
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from services.teleop.config import TeleopSettings
from shared.config import REPO_ROOT
from testbed.bench import Metric, percentile
from testbed.teleop import Session, TeleopCell, expected_tcp, make_recording, polyline_distance
from testbed.vision import scenarios as S

RECORDINGS = REPO_ROOT / "build" / "recordings" / "teleop"
HAND, SEED = "four_07fdea90", 23  # the tests use none_00b85ea4, seed 11


def _frames(truth, label) -> list[int]:
    return [f["frame_number"] for f in truth["frames"] if f["label"] == label]


def _window(s: Session, first: int, last: int, after_s: float = 0.0):
    times = s.frame_times()
    t, tcp = s.tcp()
    t0 = times[min(f for f in times if f >= first)]
    t1 = times[max(f for f in times if f <= last)] + after_s
    keep = (t >= t0) & (t <= t1)
    return t[keep], tcp[keep], np.array([st.tcp_speed for (tt, st) in s.states])[keep]


def measure(s: Session, truth: dict) -> dict[str, float]:
    if s.locked_at is None:  # nothing to measure: say why instead of scoring a robot that never moved
        raise RuntimeError(f"the session never locked: {s.status[-1].detail if s.status else 'no teleop status'}")
    out = {}
    said = next(f for f, p, *_ in s.said if p == "lock")
    circle = _frames(truth, "circle")
    gain = TeleopSettings().position.gain
    expected = expected_tcp(s, truth, TeleopSettings().mapping.R_base_teleopcam, gain, said, [said, *circle])
    _, tcp, _ = _window(s, circle[0], circle[-1], after_s=0.3)
    d = np.concatenate([polyline_distance(tcp[:, :3], expected), polyline_distance(expected, tcp[:, :3])])
    out["tracking_rms_mm"] = float(np.sqrt(np.mean(d ** 2)) * 1000)
    still = _frames(truth, "still")
    t, tcp, _ = _window(s, still[0], still[-1])
    settled = tcp[t >= t[0] + 0.5, :3]  # half a second to settle after the circle
    out["still_drift_mm"] = float(np.max(np.linalg.norm(settled - settled[0], axis=1)) * 1000)
    gone = _frames(truth, "hand gone")[0]
    arrivals = {h.frame_number: h.header.stamp - h.latency_s for _, h in s.hands}
    t_gone = min(v for f, v in arrivals.items() if f >= gone)  # UNIX time the first frame without the hand arrived
    stopped = [st.header.stamp for _, st in s.states if st.header.stamp > t_gone
               and np.linalg.norm(st.tcp_speed[:3]) < 0.001]
    out["stop_after_loss_ms"] = (stopped[0] - t_gone) * 1000 if stopped else float("nan")
    firsts: dict[float, float] = {}
    for received, cmd in s.commands:
        if cmd.origin_stamp is not None:
            firsts.setdefault(cmd.origin_stamp, received)
    lat = [1000 * (r - o) for o, r in firsts.items()]
    out["hand_to_command_p95_ms"] = percentile(lat, 95) if len(lat) > 10 else float("nan")
    # where the time goes: the camera service (frame arrival → palm published), then the rest
    published = {h.header.stamp - h.latency_s: h.header.stamp for _, h in s.hands}
    camera = [1000 * (published[o] - o) for o in firsts if o in published]
    rest = [1000 * (r - published[o]) for o, r in firsts.items() if o in published]
    out["camera_p95_ms"] = percentile(camera, 95) if len(camera) > 10 else float("nan")
    out["palm_to_command_p95_ms"] = percentile(rest, 95) if len(rest) > 10 else float("nan")
    return out


def run() -> list[Metric]:
    path = RECORDINGS / f"teleop_bench_{HAND}_{SEED}_30fps.db3"
    truth = make_recording(path, S.teleop_bench(), HAND, SEED)
    results = {}
    with tempfile.TemporaryDirectory() as tmp, TeleopCell(Path(tmp)) as cell:
        for law in ("position", "rate"):
            if law == "rate":
                cell.restart_teleop({"NOCODE_LAW": "rate"})
            print(f"== teleoperation, {law} law", flush=True)
            results[law] = measure(cell.session(path, truth, [("lock here", 20, "lock")], timeout_s=90), truth)
    p, r = results["position"], results["rate"]
    return [
        Metric("teleop.hand_to_command_p95_ms", p["hand_to_command_p95_ms"], "ms", "<= 50"),
        Metric("teleop.camera_p95_ms", p["camera_p95_ms"], "ms"),
        Metric("teleop.palm_to_command_p95_ms", p["palm_to_command_p95_ms"], "ms"),
        Metric("teleop.tracking_rms_mm", p["tracking_rms_mm"], "mm", "<= 5"),
        Metric("teleop.stop_after_loss_ms", p["stop_after_loss_ms"], "ms", "<= 300"),
        Metric("teleop.still_drift_mm", p["still_drift_mm"], "mm", "<= 1"),
        Metric("teleop.rate_tracking_rms_mm", r["tracking_rms_mm"], "mm"),
        Metric("teleop.rate_stop_after_loss_ms", r["stop_after_loss_ms"], "ms"),
        Metric("teleop.rate_still_drift_mm", r["still_drift_mm"], "mm"),
    ]
