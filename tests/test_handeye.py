"""Hand-eye calibration: the five methods on exact synthetic data, then the whole procedure in the simulated
cell (robot bridge → simulated UR10, rendered robot camera) against the simulator's ground truth."""

from __future__ import annotations

import time

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from services.handeye import calibration, planning
from services.sim_robot.config import SimRobotSettings
from services.sim_robot.ground_truth import X_base_target
from shared import topics
from shared.commands import Command
from shared.messages import FsmState, HandEyeResult, HandEyeStart, Intent, IntentSource, RobotState
from shared.poses import to_matrix
from testbed.e2e import FAST_HANDEYE
from testbed.harness import ServiceProcess
from tests.robot_support import start_sim


def rotation_deg(A, B) -> float:
    return float(np.degrees((Rotation.from_matrix(A[:3, :3]) * Rotation.from_matrix(B[:3, :3]).inv()).magnitude()))


def synthetic(n=12, noise_m=0.0, noise_rad=0.0, seed=3):
    rng = np.random.default_rng(seed)
    X_tcp_camera = to_matrix([0.03, -0.06, 0.05, 0.05, -0.02, -1.6])
    X_base_board = to_matrix([0.6, -0.4, 0.0, np.pi, 0, 0.3])
    tcps, boards = [], []
    for X_base_camera in planning.views(X_base_board[:3, 3], n, (0.4, 0.6), (10, 35), 40, seed=seed):
        X_base_tcp = X_base_camera @ np.linalg.inv(X_tcp_camera)
        X_camera_board = np.linalg.inv(X_base_camera) @ X_base_board
        X_camera_board = to_matrix([*(X_camera_board[:3, 3] + rng.normal(0, noise_m, 3)),
                                    *(Rotation.from_rotvec(rng.normal(0, noise_rad, 3))
                                      * Rotation.from_matrix(X_camera_board[:3, :3])).as_rotvec()])
        tcps.append(X_base_tcp)
        boards.append(X_camera_board)
    return X_tcp_camera, tcps, boards


def test_all_five_methods_recover_an_exact_mount():
    truth, tcps, boards = synthetic()
    cal = calibration.calibrate(tcps, boards)
    assert {r.method for r in cal.methods} == {"tsai", "park", "horaud", "andreff", "daniilidis"}
    for r in cal.methods:
        assert np.linalg.norm(r.X_tcp_camera[:3, 3] - truth[:3, 3]) < 1e-6, r.method
        assert rotation_deg(r.X_tcp_camera, truth) < 1e-6 and r.agrees


def test_a_bad_view_is_rejected_and_noise_stays_small():
    truth, tcps, boards = synthetic(n=15, noise_m=0.0003, noise_rad=0.0005)
    boards[4] = boards[4] @ to_matrix([0.02, 0, 0, 0, 0.05, 0])  # a misdetection: 20 mm, 3°
    cal = calibration.calibrate(tcps, boards)
    assert 4 in cal.views_rejected
    assert np.linalg.norm(cal.chosen.X_tcp_camera[:3, 3] - truth[:3, 3]) < 0.001
    assert rotation_deg(cal.chosen.X_tcp_camera, truth) < 0.1


def test_too_few_views_is_a_clear_error():
    _, tcps, boards = synthetic(n=2)
    with pytest.raises(ValueError, match="at least 3 views"):
        calibration.calibrate(tcps, boards)


@pytest.mark.timeout(300)
def test_hand_eye_in_the_simulated_cell_meets_the_target(broker, client, tmp_path):
    sim, host = start_sim(broker.files)
    out = tmp_path / "robot_calibration.yaml"
    procs = [sim]
    try:
        bridge = ServiceProcess("robot_bridge", broker.files, env={"NOCODE_UR__HOST": host}).start()
        procs.append(bridge)
        bridge.wait_online()
        handeye = ServiceProcess("handeye", broker.files, env={"NOCODE_OUTPUT_PATH": str(out), **FAST_HANDEYE}).start()
        procs.append(handeye)
        handeye.wait_online()
        rec = client().watch(topics.HANDEYE_RESULT, "handeye").watch(topics.ROBOT_STATE, "robot_bridge").start()
        rec.wait_for(RobotState, lambda s: s.connected and s.program_running, timeout_s=20)
        rec.bus.publish(topics.HANDEYE_START, HandEyeStart(views=8)).wait(5)
        result = rec.wait_for(HandEyeResult, lambda r: r.ok or r.reason, timeout_s=240)
    finally:
        for p in reversed(procs):
            p.stop()
    assert result.ok, result.reason
    cfg = SimRobotSettings()
    truth = to_matrix([*cfg.camera.X_flange_camera_xyz, *cfg.camera.X_flange_camera_rvec])
    chosen = to_matrix(result.X_tcp_camera)
    assert np.linalg.norm(chosen[:3, 3] - truth[:3, 3]) * 1000 <= 1.0
    assert rotation_deg(chosen, truth) <= 0.1
    assert len(result.methods) == 5 and result.chosen in {m.method for m in result.methods if m.agrees}
    assert np.linalg.norm(np.subtract(result.X_base_target[:3], X_base_target(cfg.target)[:3, 3])) * 1000 <= 2.0
    saved = yaml.safe_load(out.read_text())
    assert saved["method"] == result.chosen and len(saved["methods"]) == 5
    assert np.allclose(saved["X_tcp_camera"]["xyz"], result.X_tcp_camera[:3])


@pytest.mark.timeout(180)
def test_a_calibration_the_fsm_started_ends_when_the_fsm_dies(broker, start_service, client):
    sim, host = start_sim(broker.files)
    try:
        start_service("robot_bridge", env={"NOCODE_UR__HOST": host})
        start_service("handeye")  # the plan's own speed: a move takes long enough to be cut
        fsm = start_service("fsm")
        rec = client().watch(topics.HANDEYE_RESULT, "handeye").watch(topics.ROBOT_STATE, "robot_bridge") \
            .watch(topics.FSM_STATE, "fsm").start()
        rec.wait_for(RobotState, lambda s: s.connected and s.program_running, timeout_s=20)
        for command in (Command.robot_calibration_mode, Command.calibrate):
            rec.bus.publish(topics.INTENT, Intent(command=command, source=IntentSource.keyboard))
        rec.wait_for(FsmState, lambda s: s.sub_state == "running")
        start = rec.wait_for(RobotState).tcp_pose
        rec.wait_for(RobotState, lambda s: np.linalg.norm(np.subtract(s.tcp_pose[:3], start[:3])) > 0.005,
                     timeout_s=30)  # under way to its first view
        fsm.process.kill()
        ended = rec.wait_for(HandEyeResult, lambda r: bool(r.reason), timeout_s=30)
        assert not ended.ok and "FSM went offline" in ended.reason
        time.sleep(1.0)  # the stop's deceleration
        rec.clear()
        time.sleep(1.0)
        still = [s.tcp_pose[:3] for s in rec.of(RobotState)]
        assert still and np.ptp(still, axis=0).max() < 0.001, "the robot kept moving"
    finally:
        sim.stop()
