"""Shared by the vision tests: recordings generated at test time from a fixed seed, played through the SDK."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from testbed.vision import scenarios as S
from testbed.vision.synthetic import FixturesMissing, FrameSpec, HandPose

SEED = 11
HAND = "none_00b85ea4"
SHORT_DROPOUT, LONG_DROPOUT = 4, 15  # Kalman limit is 6 frames by default


def fault_scenario() -> list[FrameSpec]:
    t = S.target_grid()
    return (S.absent(3, "start") + S.calibration(30) + S.move(S.CALIBRATION_REFERENCE, t["T5"], 15, "approach")
            + S.hold(t["T5"], 15, "T5") + S.absent(SHORT_DROPOUT, "short dropout") + S.hold(t["T5"], 12, "T5 again")
            + S.absent(LONG_DROPOUT, "long dropout") + S.hold(t["T4"], 12, "T4")
            + [FrameSpec(HandPose(t["T4"]), False, "marker covered") for _ in range(75)])


@dataclass
class Recording:
    path: Path
    truth: dict

    def labels(self) -> list[str]:
        return [f["label"] for f in self.truth["frames"]]

    def frame(self, number: int) -> dict:
        return self.truth["frames"][number - 1]


def make(path: Path, frames: list[FrameSpec], hand: str = HAND, seed: int = SEED, scene=None) -> Recording:
    """A recording of `frames` with `hand` in the default cell, or in `scene` (testbed.vision.synthetic.Scene)."""
    from testbed.vision.make_recording import scene as default_scene
    from testbed.vision.recordings import write_synthetic

    try:
        truth_file = write_synthetic(path, scene or default_scene(hand, seed), frames)
    except FixturesMissing as exc:
        pytest.skip(f"hand photographs not available: {exc}")
    return Recording(path, json.loads(truth_file.read_text()))


def unseen_scene(index: int = 0):
    """A cell drawn as `make bench-vision` draws them, with a hand crop never used for tuning."""
    from testbed.vision.synthetic import HandCrop
    from testbed.vision.variety import evaluation_hands, varied_scene

    try:
        crops = evaluation_hands(HandCrop.load_all())
    except FixturesMissing as exc:
        pytest.skip(f"hand photographs not available: {exc}")
    return varied_scene(crops[index], np.random.default_rng((7041, index)), seed=100 + index)


def tuning_scene(hand: str, draw: tuple[int, ...]):
    """A cell drawn as `make bench-vision` draws them (random generator seeded with `draw`), with a hand crop
    of the tuning set: for failures found there, which may be reproduced and fixed."""
    from testbed.vision.synthetic import HandCrop
    from testbed.vision.variety import TUNING_HANDS, varied_scene

    assert hand in TUNING_HANDS, "the evaluation crops are for the benchmark only"
    try:
        crop = next(c for c in HandCrop.load_all() if c.name == hand)
    except FixturesMissing as exc:
        pytest.skip(f"hand photographs not available: {exc}")
    return varied_scene(crop, np.random.default_rng(draw), seed=300 + draw[1])


def error_mm(p, truth_p) -> float:
    return float(np.linalg.norm(np.asarray(p) - np.asarray(truth_p)) * 1000)
