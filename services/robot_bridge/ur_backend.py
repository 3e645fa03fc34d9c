"""Universal Robots over ur_rtde (RTDE receive, control and IO interfaces, and the dashboard client).

ur_rtde's constructors block for ever when nothing answers and hold the GIL while they do, so connect()
first checks with a plain socket, with a timeout, that an RTDE server and a dashboard answer."""

from __future__ import annotations

import logging
import socket
import struct
import time

from services.robot_bridge.backend import BackendRefused, BackendState, BackendUnavailable
from shared.messages import Pose6, SafetyState

log = logging.getLogger(__name__)
RTDE_PORT, DASHBOARD_PORT = 30004, 29999


def probe(host: str, timeout_s: float) -> None:
    """An RTDE protocol-version handshake and the dashboard's welcome line, each within timeout_s."""
    try:
        with socket.create_connection((host, RTDE_PORT), timeout=timeout_s) as s:
            s.sendall(struct.pack(">HBH", 5, ord("V"), 2))
            reply = s.recv(4)
            if len(reply) < 4 or reply[2] != ord("V"):
                raise BackendUnavailable(f"{host}:{RTDE_PORT} answered, but not as an RTDE server")
        with socket.create_connection((host, DASHBOARD_PORT), timeout=timeout_s) as s:
            if not s.recv(128).startswith(b"Connected"):
                raise BackendUnavailable(f"{host}:{DASHBOARD_PORT} is not a UR dashboard server")
    except OSError as exc:
        raise BackendUnavailable(f"no UR controller at {host} ({exc.strerror or exc}); check the address, the "
                                 "cable and that the robot is powered on") from None


class UrRtdeBackend:
    name = "ur_rtde"

    def __init__(self, host: str, connect_timeout_s: float):
        self.host, self.timeout = host, connect_timeout_s
        self.receive = self.control = self.io = self.dashboard = None
        self.mode = "idle"  # idle | path | servo | jog: what stop() has to stop

    def connect(self) -> None:
        import dashboard_client
        import rtde_control
        import rtde_io
        import rtde_receive

        probe(self.host, self.timeout)
        try:
            self.dashboard = dashboard_client.DashboardClient(self.host)
            self.dashboard.connect()
            self.receive = rtde_receive.RTDEReceiveInterface(self.host)
            self.control = rtde_control.RTDEControlInterface(self.host)
            self.io = rtde_io.RTDEIOInterface(self.host)
        except RuntimeError as exc:
            self.close()
            raise BackendUnavailable(f"ur_rtde could not connect to {self.host}: {exc}") from None
        log.info("connected to the UR controller at %s", self.host)

    def close(self) -> None:
        for part in (self.control, self.io, self.receive):
            if part is not None:
                try:
                    part.disconnect()
                except RuntimeError:
                    pass
        if self.dashboard is not None:
            self.dashboard.disconnect()
        self.receive = self.control = self.io = self.dashboard = None

    def _require(self):
        if self.control is None or not self.control.isConnected() or not self.receive.isConnected():
            raise BackendUnavailable(f"the connection to {self.host} is lost")
        return self.control

    def state(self) -> BackendState:
        r = self.receive
        if r is None or not r.isConnected():
            raise BackendUnavailable(f"the connection to {self.host} is lost")
        safety = (SafetyState.emergency_stop if r.isEmergencyStopped() else
                  SafetyState.protective_stop if r.isProtectiveStopped() else SafetyState.normal)
        running = bool(r.getRobotStatus() & 2)
        return BackendState(True, safety, running, tuple(r.getActualQ()), tuple(r.getActualTCPPose()),
                            tuple(r.getActualTCPSpeed()), float(r.getSpeedScaling()))

    def _ok(self, done: bool, what: str) -> None:
        if not done:
            raise BackendRefused(f"the controller did not accept {what} (protective stop or program not running)")

    def move_path(self, waypoints, speed, acceleration, process) -> None:
        import rtde_control

        control = self._require()
        if process:
            path = rtde_control.Path()
            for pose, blend in waypoints:
                path.addEntry(rtde_control.PathEntry(rtde_control.PathEntry.MoveP, rtde_control.PathEntry.PositionTcpPose,
                                                     [*pose, speed, acceleration, blend]))
            self._ok(control.movePath(path, True), "the path")
        else:
            self._ok(control.moveL([[*pose, speed, acceleration, blend] for pose, blend in waypoints], True),
                     "the path")
        self.mode = "path"

    def move_to(self, pose, speed, acceleration) -> None:
        self._ok(self._require().moveL(list(pose), speed, acceleration, True), "the move")
        self.mode = "path"

    def progress(self) -> int | None:
        value = self._require().getAsyncOperationProgress()
        return None if value < 0 else int(value)

    def servo(self, pose, period_s, lookahead_s, gain) -> None:
        self._ok(self._require().servoL(list(pose), 0.5, 0.5, period_s, lookahead_s, gain), "the servo target")
        self.mode = "servo"

    def jog(self, twist, acceleration) -> None:
        self._ok(self._require().speedL(list(twist), acceleration, 0.0), "the jog")
        self.mode = "jog"

    def stop(self, deceleration) -> None:
        control = self._require()
        if self.mode == "servo":
            control.servoStop()
        elif self.mode == "jog":
            control.speedStop()
        else:
            control.stopL(deceleration, False)
        self.mode = "idle"

    def set_speed_fraction(self, fraction) -> None:
        self._ok(self.io.setSpeedSlider(fraction), "the speed fraction")

    def set_tcp(self, X_flange_tcp) -> None:
        self._ok(self._require().setTcp(list(X_flange_tcp)), "the TCP")

    def protective_stop(self) -> None:
        self._require().triggerProtectiveStop()
        self.mode = "idle"

    def reset_stop(self) -> str:
        was_stopped = self.receive.isProtectiveStopped()
        self.dashboard.unlockProtectiveStop()
        self.dashboard.closeSafetyPopup()
        if self.receive.isEmergencyStopped() or self.dashboard.safetystatus() != "Safetystatus: NORMAL":
            raise BackendRefused(f"the robot stays stopped: {self.dashboard.safetystatus()}")
        control = self._require()
        if not control.isProgramRunning() and not control.reuploadScript():
            raise BackendRefused("the control program could not be restarted")
        deadline = time.monotonic() + self.timeout
        while not control.isProgramRunning():
            if time.monotonic() > deadline:
                raise BackendRefused("the control program did not start again")
            time.sleep(0.01)
        return "protective stop released" if was_stopped else "no protective stop to release"
