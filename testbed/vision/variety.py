"""Scenes that vary what a real cell varies, and the split of the hand crops into tuning and evaluation.

Everything in the vision pipeline was tuned on TUNING_HANDS (the fixtures' first four crops) in the default
scene; `make bench-vision` reports its `unseen_*` figures on the other crops, each in a scene drawn here."""

from __future__ import annotations

import numpy as np

from testbed.vision.synthetic import CameraModel, HandCrop, MarkerSpec, Scene, overhead_camera

TUNING_HANDS = ("none_00b85ea4", "none_0a71a6e8", "four_0c960166", "rock_15cb4e8b")

# (RGB, smooth texture σ, wood-like grain): grey, dark, light grey, green mat, blue-grey, brown wood.
# Skin-coloured tables (orange wood) are left out: MediaPipe's palm detector locks onto them (fixtures README).
TABLES = (((92, 96, 100), 4, 0), ((46, 48, 52), 3, 0), ((150, 150, 146), 5, 0), ((58, 82, 70), 4, 0),
          ((72, 78, 98), 4, 0), ((112, 98, 84), 4, 9))


def evaluation_hands(crops: list[HandCrop]) -> list[HandCrop]:
    return [c for c in crops if c.name not in TUNING_HANDS]


def varied_scene(crop: HandCrop, rng: np.random.Generator, seed: int) -> Scene:
    """A random cell: camera 50-80 cm above the table, tilted 3-17° toward the marker, aimed between the
    marker and the targets; table, light, hand size and thickness, left or right hand."""
    height = rng.uniform(0.50, 0.80)
    tilt = rng.uniform(0.05, 0.30)
    aim_y = rng.uniform(-0.13, -0.10)
    X_target_color = overhead_camera(height, tilt, (rng.uniform(-0.03, 0.05), aim_y - height * np.tan(tilt)))
    rgb, texture, grain = TABLES[rng.integers(len(TABLES))]
    hand = crop.mirrored() if rng.random() < 0.5 else crop
    return Scene(CameraModel(), X_target_color, MarkerSpec(), hand, hand_length_m=rng.uniform(0.18, 0.23),
                 seed=seed, table_rgb=rgb, table_texture=texture, table_grain=grain,
                 light_gain=rng.uniform(0.75, 1.25), light_gradient=rng.uniform(-0.3, 0.3),
                 finger_radius_m=rng.uniform(0.007, 0.009))
