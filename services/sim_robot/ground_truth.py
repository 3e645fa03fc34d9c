"""Where the simulated cell puts things: the simulator's ground truth, without pybullet (benchmarks and
tests compare calibrations and paths with it)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from services.sim_robot.config import MarkerBoard, TargetMarker


def X_base_board(board: MarkerBoard) -> np.ndarray:
    """The board lies face up: its frame (z into the table) is the quad's frame turned over about x."""
    X = np.eye(4)
    X[:3, :3] = (Rotation.from_rotvec(board.X_base_board_rvec) * Rotation.from_euler("x", np.pi)).as_matrix()
    X[:3, 3] = board.X_base_board_xyz
    return X


def X_base_target(marker: TargetMarker) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = Rotation.from_rotvec(marker.X_base_target_rvec).as_matrix()
    X[:3, 3] = marker.X_base_target_xyz
    return X
