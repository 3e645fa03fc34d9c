"""The design's benchmark tasks on a workpiece in front of the marker, as synthetic recordings plus the
user's script: (a) six points in a line, (b) an eleven-point zigzag, (c) four lines along the workpiece's
edges, (d) a curved contour. Positions in the target (marker) frame, metres, at the fingertip's height.

Each task knows its frames (for services.vision.recording.write_synthetic), the phrases the user says at
given frame numbers, and the ground truth: the true points and paths."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from testbed.vision import scenarios as S
from testbed.vision.synthetic import FrameSpec

SEED = 7
HAND = "none_00b85ea4"
Z = S.FINGER_HEIGHT_M
CORNERS = {"A": (-0.07, -0.105), "B": (0.07, -0.105), "C": (0.07, -0.185), "D": (-0.07, -0.185)}
CURVE_C1 = [(-0.07, -0.15), (-0.035, -0.115), (0.0, -0.15), (0.035, -0.18), (0.07, -0.15)]


def _p(xy) -> np.ndarray:
    return np.array([xy[0], xy[1], Z])


@dataclass
class Task:
    key: str
    title: str
    frames: list[FrameSpec] = field(default_factory=list)
    say: dict[int, str] = field(default_factory=dict)  # frame number (1-based) → phrase
    points: list[np.ndarray] = field(default_factory=list)  # ground truth, target frame
    paths: list[np.ndarray] = field(default_factory=list)

    @property
    def last(self) -> np.ndarray:
        return self.frames[-1].hand.p_target if self.frames and self.frames[-1].hand else np.zeros(3)

    def add(self, specs: list[FrameSpec], say_at: int | None = None, phrase: str = "") -> None:
        if say_at is not None:
            self.say[len(self.frames) + 1 + say_at] = phrase
        self.frames += specs

    def start(self) -> None:
        self.add(S.absent(5, "start"), 1, "teaching mode")
        self.add(S.calibration(110), 12, "calibrate")

    def go(self, p: np.ndarray, frames: int = 20) -> None:
        self.add(S.move(self.last, p, frames, "move"))

    def take(self, p: np.ndarray) -> None:
        self.go(p)
        self.add(S.hold(p, 40, "take"), 8, "take point")
        self.points.append(p)

    def trace(self, path: list[np.ndarray], specs: list[FrameSpec]) -> None:
        self.go(path[0])
        self.add(S.hold(path[0], 20, "begin"), 6, "begin spline")
        self.add(specs)
        self.add(S.hold(path[-1], 25, "end"), 6, "end spline")
        self.paths.append(np.array([s.hand.p_target for s in specs]))

    def finish(self) -> None:
        self.add(S.move(self.last, self.last + [0.0, -0.04, 0.03], 15, "away") + S.absent(10, "end"))


def task_a() -> Task:
    t = Task("a", "six points in a line")
    t.start()
    for x in np.linspace(-0.075, 0.075, 6):
        t.take(_p((x, -0.13)))
    t.finish()
    return t


def task_b() -> Task:
    t = Task("b", "an eleven-point zigzag")
    t.start()
    for i, x in enumerate(np.linspace(-0.075, 0.075, 11)):
        t.take(_p((x, -0.11 if i % 2 == 0 else -0.17)))
    t.finish()
    return t


def task_c() -> Task:
    t = Task("c", "four lines along the workpiece edges")
    t.start()
    for a, b in ("AB", "BC", "CD", "DA"):
        p0, p1 = _p(CORNERS[a]), _p(CORNERS[b])
        t.trace([p0, p1], S.move(p0, p1, 70, f"L{a}{b}"))
    t.finish()
    return t


def task_d() -> Task:
    t = Task("d", "a curved contour")
    t.start()
    pts = [_p(xy) for xy in CURVE_C1]
    specs = S.contour(pts, 160, "C1")
    t.trace([specs[0].hand.p_target, specs[-1].hand.p_target], specs)
    t.finish()
    return t


TASKS = {"a": task_a, "b": task_b, "c": task_c, "d": task_d}


def recording(task: Task, folder: Path) -> Path:
    """The task's recording, generated once per seed (fixture photographs → .db3 with ground truth)."""
    from testbed.vision.make_recording import scene
    from testbed.vision.recordings import is_current, write_synthetic

    path = Path(folder) / f"task_{task.key}_seed{SEED}.db3"
    if not is_current(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.stem + ".partial.db3")
        truth = write_synthetic(tmp, scene(HAND, SEED), task.frames)
        truth.rename(path.with_suffix(".truth.json"))
        tmp.rename(path)
    return path


def main(argv: list[str] | None = None) -> int:
    """python -m testbed.tasks --out build/recordings/tasks a b c d: write the tasks' recordings."""
    from testbed.vision.synthetic import FixturesMissing

    parser = argparse.ArgumentParser(prog="python -m testbed.tasks")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("tasks", nargs="+", choices=sorted(TASKS))
    args = parser.parse_args(argv)
    try:
        for key in args.tasks:
            print(f"tasks: {recording(TASKS[key](), args.out)}")
    except FixturesMissing as exc:
        print(f"tasks: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
