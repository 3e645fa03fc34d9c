"""Where the simulated cell puts things: the simulator's ground truth, without pybullet (benchmarks and
tests compare calibrations and paths with it)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from services.sim_robot.config import MarkerBoard, TargetMarker
from shared.poses import matrix, to_matrix


def X_base_board(board: MarkerBoard) -> np.ndarray:
    """The board lies face up: its frame (z into the table) is the quad's frame turned over about x."""
    R = Rotation.from_rotvec(board.X_base_board_rvec) * Rotation.from_euler("x", np.pi)
    return matrix(R.as_matrix(), board.X_base_board_xyz)


def X_base_target(marker: TargetMarker) -> np.ndarray:
    return to_matrix([*marker.X_base_target_xyz, *marker.X_base_target_rvec])
