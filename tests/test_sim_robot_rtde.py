"""The real ur_rtde clients (receive, control, IO, dashboard) against the simulated UR10 over TCP."""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from shared.poses import to_matrix, to_pose
from testbed.harness import LocalBroker
from tests.robot_support import clients, controller_wait, eventually, hang_guard, start_sim


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    with LocalBroker.on_free_ports(tmp_path_factory.mktemp("broker")) as broker:
        proc, host = start_sim(broker.files)
        receive, control, io = clients(host)
        yield host, receive, control, io, proc
        with hang_guard():
            control.stopScript()
            control.disconnect()
            io.disconnect()
            receive.disconnect()
        proc.stop()


@pytest.fixture
def rtde(sim):
    host, receive, control, io, proc = sim
    with hang_guard():
        control.moveJ([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0], 1.5, 3.0)
    return sim


def offset(pose, dx=0.0, dy=0.0, dz=0.0):
    return [pose[0] + dx, pose[1] + dy, pose[2] + dz, *pose[3:]]


def settled(receive, n=3):
    controller_wait(receive, n / 125)
    return receive.getActualTCPPose()


def test_state_reads_the_controller(rtde):
    _, receive, control, _, _ = rtde
    q = receive.getActualQ()
    assert np.allclose(q, [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0], atol=1e-6)
    assert control.isProgramRunning()
    assert not receive.isProtectiveStopped() and not receive.isEmergencyStopped()
    pose = receive.getActualTCPPose()
    assert np.allclose(control.getForwardKinematics(), pose, atol=1e-9)
    assert receive.getRobotMode() == 7 and receive.getSafetyMode() == 1


def test_movej_reaches_joint_target(rtde):
    _, receive, control, _, _ = rtde
    target = [0.3, -1.4, 1.3, -1.5, -1.5708, 0.2]
    with hang_guard():
        assert control.moveJ(target, 1.0, 2.0)
    assert eventually(lambda: np.allclose(receive.getActualQ(), target, atol=1e-9)), receive.getActualQ()


def test_movel_final_pose_error_below_a_tenth_of_a_millimetre(rtde):
    _, receive, control, _, _ = rtde
    start = receive.getActualTCPPose()
    target = offset(start, 0.08, -0.05, -0.10)
    t0 = time.monotonic()
    with hang_guard():
        assert control.moveL(target, 0.25, 1.2)
    elapsed = time.monotonic() - t0
    error_mm = 1000 * np.linalg.norm(np.subtract(settled(receive)[:3], target[:3]))
    assert error_mm < 0.1
    # trapezoid at 0.25 m/s over 0.138 m: at least the cruise time, never instantaneous
    assert elapsed > 0.138 / 0.25


def test_path_with_blend_rounds_the_corner(rtde):
    _, receive, control, _, _ = rtde
    start = receive.getActualTCPPose()
    corner = offset(start, 0.10)
    end = offset(start, 0.10, 0.10)
    samples = []
    with hang_guard():
        assert control.moveL([[*corner, 0.2, 1.0, 0.03], [*end, 0.2, 1.0, 0.0]], True)
        deadline = time.monotonic() + 30  # a guard: the move takes about 1 s of the controller's time
        while time.monotonic() < deadline:
            samples.append(receive.getActualTCPPose()[:3])
            if control.getAsyncOperationProgress() < 0 and np.allclose(samples[-1], end[:3], atol=1e-6):
                break
            time.sleep(0.002)
    closest_mm = 1000 * min(np.linalg.norm(np.subtract(p, corner[:3])) for p in samples)
    assert 3.0 < closest_mm < 30.0  # cut the corner, inside the 30 mm blend zone
    assert 1000 * np.linalg.norm(np.subtract(settled(receive)[:3], end[:3])) < 0.1


def test_servol_stream_is_followed(rtde):
    _, receive, control, _, _ = rtde
    start = receive.getActualTCPPose()
    with hang_guard():
        for i in range(1, 126):  # one second at 125 Hz, 40 mm along y
            t = control.initPeriod()
            control.servoL(offset(start, dy=0.04 * i / 125), 0.5, 0.5, 1 / 125, 0.1, 300)
            control.waitPeriod(t)
        # the servo closes in on the last target in the controller's time, which a busy machine stretches:
        # stopped once it is there (or after 2 s, and then the assertion says how far it got)
        eventually(lambda: abs(receive.getActualTCPPose()[1] - start[1] - 0.04) < 2e-4, timeout_s=2.0)
        control.servoStop()
    moved = np.subtract(settled(receive)[:3], start[:3])
    assert np.allclose(moved, [0, 0.04, 0], atol=5e-4), moved


def test_servol_that_only_turns_the_tool_keeps_the_tcp_in_place_however_bunched(rtde):
    """servol is linear in tool space: a stream that arrives late and bunched (three targets 0.1 rad apart,
    each followed by a gap) turns the tool about the TCP without moving it."""
    _, receive, control, _, _ = rtde
    start = receive.getActualTCPPose()
    X_start = to_matrix(start)
    seen = []

    def turn_now():
        return Rotation.from_matrix(to_matrix(seen[-1])[:3, :3] @ X_start[:3, :3].T).magnitude() if seen else 0.0

    with hang_guard():
        for k in (1, 2, 3):
            X = X_start.copy()
            X[:3, :3] = Rotation.from_rotvec([0.1 * k, 0.0, 0.0]).as_matrix() @ X_start[:3, :3]
            control.servoL(to_pose(X), 0.5, 0.5, 1 / 125, 0.1, 300)
            controller_wait(receive, 0.3, during=lambda: seen.append(receive.getActualTCPPose()))
        # the last target followed to its end before the stop (the gaps above may have been shorter, as a
        # late stream's are: this process reads the controller's packages late on a busy machine)
        controller_wait(receive, 1.0, during=lambda: seen.append(receive.getActualTCPPose()),
                        until=lambda: turn_now() > 0.299)
        control.servoStop()
    turned = turn_now()
    seen = np.array(seen)
    assert turned > 0.25, turned
    drift = np.linalg.norm(seen[:, :3] - start[:3], axis=1).max()
    assert drift < 1e-4, f"the TCP moved {1000 * drift:.2f} mm"


def test_speedl_moves_along_the_twist_until_speed_stop(rtde):
    _, receive, control, _, _ = rtde
    start, began = receive.getActualTCPPose(), receive.getTimestamp()
    with hang_guard():
        control.speedL([0.0, 0.0, 0.05, 0, 0, 0], 0.5, 0.0)
        controller_wait(receive, 0.5)
        control.speedStop()
    controller_wait(receive, 0.2)
    stopped, ended = settled(receive), receive.getTimestamp()
    moved = np.subtract(stopped[:3], start[:3])
    # at least 0.5 s of the controller's time at 0.05 m/s, less the ramp up; at most as long as it ran: on a
    # busy machine the stop reaches a controller catching up on its clock later in the controller's time
    assert 0.02 < moved[2] <= 0.05 * (ended - began) and abs(moved[0]) < 1e-4 and abs(moved[1]) < 1e-4, \
        (moved, ended - began)
    assert np.allclose(receive.getActualTCPSpeed(), 0, atol=1e-9)
    controller_wait(receive, 0.2)
    assert np.allclose(receive.getActualTCPPose(), stopped, atol=1e-9), "stopped, it stays"


def test_async_move_then_stopl_stops_short(rtde):
    _, receive, control, _, _ = rtde
    start = receive.getActualTCPPose()
    target = offset(start, dz=-0.3)
    with hang_guard():
        assert control.moveL(target, 0.2, 1.0, True)
        assert control.getAsyncOperationProgress() >= 0
        controller_wait(receive, 0.4)
        control.stopL(2.0)
    assert eventually(lambda: control.getAsyncOperationProgress() < 0)
    travelled = start[2] - settled(receive)[2]
    assert 0.02 < travelled < 0.2


def test_unreachable_pose_is_a_protective_stop_until_released(rtde):
    _, receive, control, _, _ = rtde
    far = offset(receive.getActualTCPPose(), 0.0, 0.0, 1.2)  # 1.2 m above: beyond the arm's reach
    with hang_guard():
        assert control.moveL(far, 0.25, 1.2) is False
        assert eventually(receive.isProtectiveStopped)
        assert not control.isProgramRunning()
        import dashboard_client
        dash = dashboard_client.DashboardClient(rtde[0])
        dash.connect()
        assert dash.safetystatus() == "Safetystatus: PROTECTIVE_STOP"
        dash.unlockProtectiveStop()
        assert dash.safetystatus() == "Safetystatus: NORMAL"
        dash.disconnect()
        assert control.reuploadScript()
        deadline = time.monotonic() + 5
        while not control.isProgramRunning() and time.monotonic() < deadline:
            time.sleep(0.01)
    # the receive interface's own stream says so too, once this process has read that far (a busy machine's
    # test process read it late: still stopped after the control interface's program ran again)
    assert eventually(lambda: not receive.isProtectiveStopped(), timeout_s=5.0)
    with hang_guard():
        assert control.moveL(offset(receive.getActualTCPPose(), dz=-0.01), 0.1, 1.0)


def test_standard_digital_output_through_the_io_interface(rtde):
    _, receive, _, io, _ = rtde
    with hang_guard():
        assert io.setStandardDigitalOut(3, True)
        assert eventually(lambda: receive.getDigitalOutState(3))
        assert io.setStandardDigitalOut(3, False)
        assert eventually(lambda: not receive.getDigitalOutState(3))


def test_set_tcp_moves_the_reported_tool_point(rtde):
    _, receive, control, _, _ = rtde
    flange = receive.getActualTCPPose()
    with hang_guard():
        assert control.setTcp([0, 0, 0.1, 0, 0, 0])
        expected = to_pose(to_matrix(flange) @ to_matrix([0, 0, 0.1, 0, 0, 0]))
        assert eventually(lambda: np.allclose(receive.getActualTCPPose(), expected, atol=1e-9))
        assert control.setTcp([0, 0, 0, 0, 0, 0])


def test_a_second_client_connects_after_a_clean_disconnect(rtde):
    import rtde_receive
    host = rtde[0]
    with hang_guard():
        other = rtde_receive.RTDEReceiveInterface(host)
        assert other.isConnected()
        other.disconnect()
        again = rtde_receive.RTDEReceiveInterface(host)
        assert len(again.getActualQ()) == 6
        again.disconnect()


def _send_script(host: str, text: str) -> None:
    import socket
    with socket.create_connection((host, 30003), timeout=5) as s:
        s.sendall(text.encode())


def test_generated_urscript_runs_as_a_program_on_the_controller(rtde):
    """What playback writes for a UR controller, sent to the script port as a user would, runs as-is."""
    from shared.program import PlaybackParameters
    from shared.robot_code.codegen import CodeHeader, urscript
    from shared.robot_code.conversion import RobotWaypoint

    host, receive, control, _, _ = rtde
    start = receive.getActualTCPPose()
    corner, end = offset(start, 0.06), offset(start, 0.06, 0.06, -0.02)
    waypoints = [RobotWaypoint(tuple(corner), 0.01, "spline"), RobotWaypoint(tuple(end), 0.0, "spline")]
    text = urscript(CodeHeader("on sim", 1, "2026-01-01T00:00:00+00:00"), waypoints,
                    PlaybackParameters(speed_mps=0.2, acceleration_mps2=1.0, blend_m=0.01, motion="process"))
    samples = []
    with hang_guard():
        _send_script(host, text)
        assert eventually(control.isProgramRunning)
        deadline = time.monotonic() + 30  # a guard: the program takes about 1 s of the controller's time
        while control.isProgramRunning() and time.monotonic() < deadline:
            samples.append(receive.getActualTCPPose()[:3])
            time.sleep(0.004)
        assert 1000 * np.linalg.norm(np.subtract(settled(receive)[:3], end[:3])) < 0.1
        closest_mm = 1000 * min(np.linalg.norm(np.subtract(p, corner[:3])) for p in samples)
        assert 1.0 < closest_mm < 10.0  # blended through the corner
        _send_script(host, "def broken():\n  movel(pose_var, a=1, v=0.1)\nend\n")  # not a literal: refused
        time.sleep(0.1)
        assert not control.isProgramRunning()
        assert np.allclose(receive.getActualTCPPose()[:3], end[:3], atol=1e-7)
        assert control.reuploadScript()
        assert eventually(control.isProgramRunning, 5)
