"""Scripted hand motions for synthetic recordings: held points, straight lines, circles, free contours,
dropouts and a covered marker. Every scenario is a list of FrameSpec with a label per frame."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from services.vision.config import CalibrationConfig
from testbed.vision.synthetic import FrameSpec, HandPose

FINGER_HEIGHT_M = 0.012  # fingertip apex above the table while pointing


def hold(p, frames: int, label: str, yaw: float = 0.0, pitch: float = 0.0) -> list[FrameSpec]:
    return [FrameSpec(HandPose(np.asarray(p, float), yaw, pitch), label=label) for _ in range(frames)]


def move(p0, p1, frames: int, label: str, yaw: float = 0.0, pitch: float = 0.0) -> list[FrameSpec]:
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    return [FrameSpec(HandPose(p0 + (p1 - p0) * s, yaw, pitch), label=label) for s in np.linspace(0, 1, frames)]


def absent(frames: int, label: str = "absent", marker_visible: bool = True) -> list[FrameSpec]:
    return [FrameSpec(None, marker_visible, label) for _ in range(frames)]


def circle(center, radius: float, frames: int, label: str = "circle", yaw: float = 0.0) -> list[FrameSpec]:
    c = np.asarray(center, float)
    a = np.linspace(0, 2 * np.pi, frames)
    return [FrameSpec(HandPose(c + radius * np.array([np.cos(t), np.sin(t), 0.0]), yaw), label=label) for t in a]


def contour(points, frames: int, label: str = "contour", yaw: float = 0.0) -> list[FrameSpec]:
    pts = np.asarray(points, float)
    spline = CubicSpline(np.linspace(0, 1, len(pts)), pts, bc_type="natural")
    return [FrameSpec(HandPose(spline(s), yaw), label=label) for s in np.linspace(0, 1, frames)]


def target_grid(spacing: float = 0.06, height: float = FINGER_HEIGHT_M) -> dict[str, np.ndarray]:
    """T1..T9: a 3 x 3 grid on the user's side of the marker (the hand must not cover the marker)."""
    points = {}
    for i, y in enumerate((-0.06, -0.06 - spacing, -0.06 - 2 * spacing)):
        for j, x in enumerate((-spacing, 0.0, spacing)):
            points[f"T{3 * i + j + 1}"] = np.array([x, y, height])
    return points


CALIBRATION_REFERENCE = np.array(CalibrationConfig().reference_target)


def calibration(frames: int = 40, yaw: float = 0.0, pitch: float = 0.0) -> list[FrameSpec]:
    """The fingertip held on the default calibration reference (the middle of the marker's near edge)."""
    return hold(CALIBRATION_REFERENCE, frames, "calibrate", yaw, pitch)


def demo() -> list[FrameSpec]:
    """What `make demo` plays: calibrate on the marker, point at three targets, trace a line and a circle."""
    t = target_grid()
    return (absent(5, "start") + calibration(120) + move(CALIBRATION_REFERENCE, t["T1"], 25, "approach")
            + hold(t["T1"], 20, "T1") + move(t["T1"], t["T3"], 30, "to T3") + hold(t["T3"], 20, "T3")
            + move(t["T3"], t["T5"], 20, "to T5") + hold(t["T5"], 20, "T5")
            + move(t["T5"], t["T7"], 45, "line") + absent(10, "away")
            + circle(t["T5"], 0.05, 90, "circle") + absent(5, "end"))


SCENARIOS = {"demo": demo}


def teleop() -> list[FrameSpec]:
    """The teleoperation camera: the hand held up, moved 5 cm to the right and back, then withdrawn."""
    start = np.array([0.0, -0.12, 0.10])
    right = start + [0.05, 0.0, 0.0]
    return (absent(5, "start") + hold(start, 30, "lock here") + move(start, right, 30, "move right")
            + hold(right, 30, "right") + absent(15, "hand gone"))


SCENARIOS["teleop"] = teleop

TELEOP_START = np.array([0.0, -0.12, 0.10])  # the palm held up in front of the teleoperation camera


def teleop_square(side: float = 0.05, frames_per_side: int = 30, still_frames: int = 30,
                  lock_frames: int = 40, start_frames: int = 5) -> list[FrameSpec]:
    """Teleoperation: no hand for `start_frames`, then held up (lock here), a square traced in the camera's
    view, held still, withdrawn."""
    a = TELEOP_START
    corners = [a, a + [side, 0, 0], a + [side, side, 0], a + [0, side, 0], a]
    path = []
    for p0, p1 in zip(corners[:-1], corners[1:]):
        path += move(p0, p1, frames_per_side, "square")
    return (absent(start_frames, "start") + hold(a, lock_frames, "lock here") + path
            + hold(a, still_frames, "still") + absent(20, "hand gone"))


SCENARIOS["teleop_square"] = teleop_square


def teleop_bench(radius: float = 0.04, circle_frames: int = 150, still_frames: int = 330) -> list[FrameSpec]:
    """make bench-teleop: a circle traced after the lock, ten seconds and more held still, then a move to the
    right during which the hand leaves the view."""
    a = TELEOP_START
    center = a + [radius, 0.0, 0.0]
    turn = [FrameSpec(HandPose(center + radius * np.array([-np.cos(t), np.sin(t), 0.0])), label="circle")
            for t in np.linspace(0, 2 * np.pi, circle_frames)]
    return (absent(5, "start") + hold(a, 40, "lock here") + turn + hold(a, still_frames, "still")
            + move(a, a + [0.08, 0.0, 0.0], 40, "moving")[:20] + absent(30, "hand gone"))


SCENARIOS["teleop_bench"] = teleop_bench
