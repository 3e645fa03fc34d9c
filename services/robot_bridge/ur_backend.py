"""Universal Robots over ur_rtde (RTDE receive, control and IO interfaces, and the dashboard client).

ur_rtde runs in a worker process of its own: its constructors block for ever when nothing answers (holding
the GIL), and when a controller disappears its background threads can throw past Python and terminate the
process ("terminate called after throwing ... Broken pipe", seen here). The bridge talks to the worker over
a pipe with a timeout on every call; a dead or silent worker is a lost connection, and a new worker is
started on reconnect. Before any ur_rtde constructor runs, a plain socket checks that RTDE and the
dashboard answer."""

from __future__ import annotations

import logging
import multiprocessing
import os
import socket
import struct
import time

from services.robot_bridge.backend import BackendRefused, BackendState, BackendUnavailable, register
from shared.messages import SafetyState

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


class UrRtdeSession:
    """The ur_rtde objects, inside the worker process."""

    def __init__(self, host: str, connect_timeout_s: float):
        self.host, self.timeout = host, connect_timeout_s
        self.receive = self.control = self.io = self.dashboard = None
        self.mode = "idle"  # idle | path | servo | jog (tool or joints): what stop() has to stop

    def connect(self) -> None:
        import dashboard_client
        import rtde_control
        import rtde_io
        import rtde_receive

        try:
            self.dashboard = dashboard_client.DashboardClient(self.host)
            self.dashboard.connect()
            self.receive = rtde_receive.RTDEReceiveInterface(self.host)
            self.io = rtde_io.RTDEIOInterface(self.host)
            # a protectively stopped controller runs no script, and ur_rtde's control interface cannot start
            # without one: it is made by reset_stop (a bridge restarted after an emergency stop, for one)
            if not self.receive.isProtectiveStopped():
                self.control = rtde_control.RTDEControlInterface(self.host)
        except RuntimeError as exc:
            self._disconnect_all()
            raise BackendUnavailable(f"ur_rtde could not connect to {self.host}: {exc}") from None
        log.info("connected to the UR controller at %s%s", self.host,
                 "" if self.control else " (protectively stopped: motion waits for reset_stop)")

    def close(self) -> None:
        """The control script is stopped on the controller; the worker process then ends without ur_rtde's
        disconnects and destructors (each waits 0.5 s in its own threads: 2 s per close, measured here) and
        the OS closes the sockets."""
        if self.control is not None and self.control.isConnected():  # a lost controller has nothing to stop
            try:
                self.control.stopScript()
            except RuntimeError:
                pass
        if self.dashboard is not None:
            self.dashboard.disconnect()

    def _disconnect_all(self) -> None:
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
        if self.receive is None or not self.receive.isConnected():
            raise BackendUnavailable(f"the connection to {self.host} is lost")
        if self.control is None:
            raise BackendRefused("the robot is protectively stopped: send reset_stop first")
        if not self.control.isConnected():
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
            path, entry = rtde_control.Path(), rtde_control.PathEntry
            for pose, blend in waypoints:
                path.addEntry(entry(entry.MoveP, entry.PositionTcpPose, [*pose, speed, acceleration, blend]))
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

    def jog_joint(self, speeds, acceleration) -> None:
        self._ok(self._require().speedJ(list(speeds), acceleration, 0.0), "the joint jog")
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
        if self.control is None:  # connected while stopped: it still is
            return
        self._require().triggerProtectiveStop()
        self.mode = "idle"

    def reset_stop(self) -> str:
        was_stopped = self.receive.isProtectiveStopped()
        self.dashboard.unlockProtectiveStop()
        self.dashboard.closeSafetyPopup()
        if self.receive.isEmergencyStopped() or self.dashboard.safetystatus() != "Safetystatus: NORMAL":
            raise BackendRefused(f"the robot stays stopped: {self.dashboard.safetystatus()}")
        if self.control is None:
            import rtde_control

            try:
                self.control = rtde_control.RTDEControlInterface(self.host)  # uploads and starts the script
            except RuntimeError as exc:
                raise BackendRefused(f"the control program could not be started: {exc}") from None
        control = self._require()
        if not control.isProgramRunning() and not control.reuploadScript():
            raise BackendRefused("the control program could not be restarted")
        deadline = time.monotonic() + self.timeout
        while not control.isProgramRunning():
            if time.monotonic() > deadline:
                raise BackendRefused("the control program did not start again")
            time.sleep(0.01)
        # the dashboard answers before the state stream shows it: a move right after the reset was refused as
        # still protectively stopped (a suite run on a busy machine)
        while self.receive.isProtectiveStopped():
            if time.monotonic() > deadline:
                raise BackendRefused("the robot's state still reports a protective stop after the reset")
            time.sleep(0.008)
        return "protective stop released" if was_stopped else "no protective stop to release"


def _worker(conn, host: str, connect_timeout_s: float) -> None:
    session = UrRtdeSession(host, connect_timeout_s)
    while True:
        try:
            name, args = conn.recv()
        except EOFError:
            break
        try:
            conn.send(("ok", getattr(session, name)(*args)))
        except BackendRefused as exc:
            conn.send(("refused", str(exc)))
        except (BackendUnavailable, RuntimeError) as exc:
            conn.send(("unavailable", str(exc)))
        if name == "close":
            conn.close()
            os._exit(0)  # see UrRtdeSession.close


class UrRtdeBackend:
    """The bridge's side: every call crosses to the worker process, each with a timeout."""

    name = "ur_rtde"
    CALL_TIMEOUT_S = 2.0

    def __init__(self, host: str, connect_timeout_s: float):
        self.host, self.timeout = host, connect_timeout_s
        self.process = None
        self.conn = None

    def connect(self) -> None:
        probe(self.host, self.timeout)
        ctx = multiprocessing.get_context("spawn")
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker, args=(child, self.host, self.timeout), daemon=True,
                                   name="ur_rtde")
        self.process.start()
        child.close()
        self._call("connect", timeout_s=self.timeout + 15)

    def _call(self, name: str, *args, timeout_s: float | None = None):
        if self.process is None or not self.process.is_alive():
            raise BackendUnavailable(f"the connection to {self.host} is lost (ur_rtde worker not running)")
        try:
            self.conn.send((name, args))
            if not self.conn.poll(timeout_s or self.CALL_TIMEOUT_S):
                raise BackendUnavailable(f"{self.host} did not answer {name} within "
                                         f"{timeout_s or self.CALL_TIMEOUT_S:g} s")
            kind, value = self.conn.recv()
        except (EOFError, OSError):
            raise BackendUnavailable(f"the connection to {self.host} is lost (ur_rtde worker ended)") from None
        if kind == "refused":
            raise BackendRefused(value)
        if kind == "unavailable":
            raise BackendUnavailable(value)
        return value

    def close(self) -> None:
        if self.process is None:
            return
        try:
            if self.process.is_alive():
                self._call("close", timeout_s=3.0)
        except (BackendUnavailable, BackendRefused):
            pass
        self.process.join(timeout=2)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()
        self.process = self.conn = None

    def state(self) -> BackendState:
        return self._call("state")

    def move_path(self, waypoints, speed, acceleration, process) -> None:
        self._call("move_path", waypoints, speed, acceleration, process, timeout_s=10.0)

    def move_to(self, pose, speed, acceleration) -> None:
        self._call("move_to", pose, speed, acceleration)

    def progress(self) -> int | None:
        return self._call("progress")

    def servo(self, pose, period_s, lookahead_s, gain) -> None:
        self._call("servo", pose, period_s, lookahead_s, gain)

    def jog(self, twist, acceleration) -> None:
        self._call("jog", twist, acceleration)

    def jog_joint(self, speeds, acceleration) -> None:
        self._call("jog_joint", speeds, acceleration)

    def stop(self, deceleration) -> None:
        self._call("stop", deceleration, timeout_s=10.0)

    def set_speed_fraction(self, fraction) -> None:
        self._call("set_speed_fraction", fraction)

    def set_tcp(self, X_flange_tcp) -> None:
        self._call("set_tcp", X_flange_tcp)

    def protective_stop(self) -> None:
        self._call("protective_stop")

    def reset_stop(self) -> str:
        return self._call("reset_stop", timeout_s=self.timeout + 5)


@register("ur_rtde")
def _from_settings(settings) -> UrRtdeBackend:
    return UrRtdeBackend(settings.ur.host, settings.ur.connect_timeout_s)
