"""MQTT ↔ backend. One worker thread owns the backend (ur_rtde objects are not thread-safe): it takes
commands from a queue, publishes state at a steady rate, follows running moves, runs the watchdog of servo
and jog streams, and reconnects after a loss. An emergency stop bypasses the queue."""

from __future__ import annotations

import logging
import queue
import threading
import time

from services.robot_bridge import (
    safety,
    ur_backend,  # noqa: F401  (registers the ur_rtde backend)
)
from services.robot_bridge.backend import BACKENDS, BackendRefused, BackendUnavailable, RobotBackend
from services.robot_bridge.config import RobotBridgeSettings
from shared import topics
from shared.bus import Bus
from shared.config import ConfigError
from shared.messages import (
    Availability,
    EmergencyStop,
    Jog,
    JogJoint,
    MovePath,
    MoveTo,
    Pose6,
    ResetStop,
    RobotCommand,
    RobotConnection,
    RobotLink,
    RobotOutcome,
    RobotResult,
    RobotState,
    SafetyState,
    ServiceStatus,
    ServoTo,
    SetSpeedFraction,
    SetTcp,
    StopMotion,
)

log = logging.getLogger(__name__)
STREAMS = (ServoTo, Jog, JogJoint)


def supersedes(newer: RobotCommand, older: RobotCommand) -> bool:
    """A stream's next target replaces the one before it (as servoj and speedl do on the controller)."""
    return (newer.command_id == older.command_id and isinstance(older.action, STREAMS)
            and type(newer.action) is type(older.action))


def make_backend(settings: RobotBridgeSettings) -> RobotBackend:
    if settings.backend not in BACKENDS:
        raise ConfigError(f"backend: {settings.backend!r} is not a robot backend (have: {', '.join(sorted(BACKENDS))})")
    return BACKENDS[settings.backend](settings)


class RobotBridge:
    def __init__(self, settings: RobotBridgeSettings, bus: Bus, backend: RobotBackend | None = None):
        self.settings, self.bus = settings, bus
        self.backend = backend or make_backend(settings)
        self.commands: queue.Queue[RobotCommand] = queue.Queue(maxsize=1000)
        self.next_command: RobotCommand | None = None  # taken from the queue, not executed yet
        self.estop = threading.Event()
        self.estop_reason = ""
        self.latch = settings.estop_latch_dir / f"{settings.cell}.estop"
        if self.latch.exists():  # stopped before a restart: still stopped
            self.estop_reason = f"{self.latch.read_text().strip()} (before the bridge restarted)"
            self.estop.set()
            log.warning("%s", self.estop_reason)
        self.stopping = threading.Event()
        self.connected = False
        self.link: tuple[RobotLink, str] | None = None  # last published connection state
        self.last_state = None
        self.active: RobotCommand | None = None  # the move being followed
        self.last_waypoint: int | None = None
        self.stream_kind: str | None = None
        self.servo_target: Pose6 | None = None  # the servo stream's last target
        self.stream_seen = 0.0
        self.thread = threading.Thread(target=self._run, daemon=True, name="robot-bridge")
        bus.subscribe(topics.ROBOT_COMMAND, self._on_command)
        bus.subscribe(topics.ESTOP, self._on_estop)
        self.fsm_online = False
        self.fsm_lost = threading.Event()  # the main controller died: what it set moving stops
        bus.subscribe(topics.STATUS, self._on_fsm_status, publisher="fsm")

    def start(self) -> None:
        self.thread.start()

    def stop(self) -> None:
        self.stopping.set()
        self.thread.join(timeout=5)

    # ---- MQTT side (paho's thread) -----------------------------------------------------------------------

    def _on_command(self, msg: RobotCommand, _topic: str) -> None:
        try:
            self.commands.put_nowait(msg)
        except queue.Full:
            self._result(msg, RobotOutcome.refused, "the bridge is overloaded")

    def _on_estop(self, msg: EmergencyStop, _topic: str) -> None:
        log.warning("emergency stop from %s: %s", msg.header.source, msg.reason)
        self.estop_reason = f"emergency stop from {msg.header.source}: {msg.reason}"
        self.estop.set()
        try:  # kept until reset_stop, written whole (a torn file would still latch: it exists)
            self.latch.parent.mkdir(parents=True, exist_ok=True)
            partial = self.latch.with_suffix(".partial")
            partial.write_text(self.estop_reason + "\n")
            partial.replace(self.latch)
        except OSError as exc:  # the stop itself holds; only its survival of a restart is lost
            log.error("cannot keep the emergency stop in %s: %s", self.latch, exc)

    def _on_fsm_status(self, msg: ServiceStatus, _topic: str) -> None:
        online = msg.availability is Availability.online
        if self.fsm_online and not online:
            log.warning("the FSM went offline (%s): stopping any motion", msg.detail)
            self.fsm_lost.set()
        self.fsm_online = online

    def _result(self, cmd: RobotCommand, outcome: RobotOutcome, detail: str = "", waypoint: int | None = None):
        self.bus.publish(topics.ROBOT_RESULT, RobotResult(command_id=cmd.command_id, kind=cmd.action.kind,
                                                          outcome=outcome, detail=detail, waypoint=waypoint))

    # ---- worker ----------------------------------------------------------------------------------------------

    def _run(self) -> None:
        period = 1.0 / self.settings.state_rate_hz
        next_state = 0.0
        while not self.stopping.is_set():
            if not self.connected:
                self._connect()
                continue
            try:
                if self.estop.is_set():
                    self._emergency_stop()
                if self.fsm_lost.is_set():
                    self.fsm_lost.clear()
                    if self.active is not None or self.stream_kind is not None:
                        self._stop_motion(self.settings.safety.max_acceleration_mps2,
                                          "the main controller (fsm) went offline")
                self._drain_commands(timeout=min(period, self.settings.safety.watchdog_s / 4), until=next_state)
                now = time.monotonic()
                self._watch(now)
                if now >= next_state:
                    self._publish_state()
                    next_state = now + period
            except BackendUnavailable as exc:
                self._lost(str(exc))
            except BackendRefused as exc:
                log.warning("the robot refused: %s", exc)
            except Exception:  # the worker must outlive a bug in one command: log it, keep the robot watched
                log.exception("robot bridge worker error")
                self.stopping.wait(0.1)
        self._disconnect()

    def _connect(self) -> None:
        try:
            self.backend.connect()
            self.connected = True
            self._publish_link(RobotLink.online, "")
            self._publish_state()
        except BackendUnavailable as exc:
            self._publish_link(RobotLink.broken, str(exc))
            self._publish_offline(str(exc))
            self._refuse_while_offline(str(exc), self.settings.reconnect_s)

    def _refuse_while_offline(self, reason: str, seconds: float) -> None:
        """Until the next try to connect: every command is answered at once, not kept for a robot that may be
        back in a second or an hour (its sender would hear nothing, and then a refusal for its age)."""
        deadline = time.monotonic() + seconds
        while not self.stopping.is_set() and (left := deadline - time.monotonic()) > 0:
            cmd, self.next_command = self.next_command, None
            if cmd is None:
                try:
                    cmd = self.commands.get(timeout=min(left, 0.1))  # and a stop of the bridge heard within 0.1 s
                except queue.Empty:
                    continue
            self._result(cmd, RobotOutcome.refused, f"no robot connected ({reason}): give it again once the "
                                                    "robot is back")

    def _disconnect(self) -> None:
        if self.connected:
            try:
                self.backend.stop(2.0)
            except (BackendUnavailable, BackendRefused):
                pass
        self.backend.close()
        self._publish_link(RobotLink.offline, "the robot bridge stopped")

    def _lost(self, reason: str) -> None:
        log.error("robot connection lost: %s", reason)
        if self.active is not None:
            self._result(self.active, RobotOutcome.failed, f"connection lost: {reason}")
            self.active = None
        self.stream_kind = None
        self.connected = False
        self.backend.close()
        self._publish_link(RobotLink.broken, reason)
        self._publish_offline(reason)

    def _publish_link(self, link: RobotLink, detail: str) -> None:
        if self.link != (link, detail):
            self.link = (link, detail)
            self.bus.publish(topics.ROBOT_CONNECTION, RobotConnection(backend=self.backend.name, link=link,
                                                                      detail=detail)).wait(2.0)

    def _publish_offline(self, reason: str) -> None:
        self.bus.publish(topics.ROBOT_STATE, RobotState(backend=self.backend.name, connected=False, detail=reason))

    def _publish_state(self) -> None:
        s = self.backend.state()
        self.last_state = s
        detail = self.estop_reason if self.estop.is_set() else ""
        self.bus.publish(topics.ROBOT_STATE, RobotState(
            backend=self.backend.name, connected=True, safety=s.safety, program_running=s.program_running,
            moving=self.active is not None or self.stream_kind is not None, q=s.q, tcp_pose=s.tcp_pose,
            tcp_speed=s.tcp_speed, speed_fraction=min(max(s.speed_fraction, 0.0), 1.0),
            active_command=self.active.command_id if self.active else "", detail=detail))

    def _emergency_stop(self) -> None:
        """Stop now, then hold a protective stop so nothing moves until a reset."""
        if self.last_state is not None and self.last_state.safety != SafetyState.normal and self.active is None:
            return
        try:
            self.backend.stop(10.0)
        except BackendRefused:
            pass
        self.backend.protective_stop()
        if self.active is not None:
            self._result(self.active, RobotOutcome.stopped, self.estop_reason)
            self.active = None
        self.stream_kind = None
        self.last_state = self.backend.state()

    def _next(self) -> RobotCommand | None:
        try:
            return self.commands.get_nowait()
        except queue.Empty:
            return None

    def _drain_commands(self, timeout: float, until: float) -> None:
        """The queued commands in order, until the queue is empty, an e-stop comes or `until` (monotonic, the
        next state): a backlog keeps neither the state, the watchdog nor an e-stop waiting. A bridge behind its
        stream (a busy machine) goes for the newest target queued, not every one of a second ago in turn."""
        cmd, self.next_command = self.next_command, None
        if cmd is None:
            try:
                cmd = self.commands.get(timeout=timeout)
            except queue.Empty:
                return
        while True:
            following, periods = self._next(), 1
            while following is not None and supersedes(following, cmd):
                cmd, following, periods = following, self._next(), periods + 1
            self._execute(cmd, periods)
            if following is None:
                return
            if self.estop.is_set() or time.monotonic() >= until:
                self.next_command = following
                return
            cmd = following

    def _execute(self, cmd: RobotCommand, periods: int = 1) -> None:
        """periods: how many of the stream's periods this target spans (the targets it replaced, plus one)."""
        action = cmd.action
        if self.estop.is_set() and not isinstance(action, ResetStop):
            self._result(cmd, RobotOutcome.refused, f"{self.estop_reason}; send reset_stop first")
            return
        age, limit = time.time() - cmd.header.stamp, self.settings.bus.command_max_age_s
        if age > limit and not isinstance(action, StopMotion):
            # fresh when it came, but it waited here (the robot's link was down, a backlog): not given now
            self._result(cmd, RobotOutcome.refused, f"stamped {age:.1f} s ago, before the robot could take it (more "
                                                    f"than bus.command_max_age_s, {limit:g} s): give it again")
            if isinstance(action, STREAMS) and self.stream_kind is not None:
                self._stop_motion(2.0, "stream stopped: its targets came too late")
            return
        if isinstance(action, ServoTo):
            # a servo target is judged against the TCP now: the last published state is up to a state period
            # old (longer on a busy machine), and a stream runs ahead of it by its speed times that age
            self.last_state = self.backend.state()
        state = self.last_state or self.backend.state()
        if state.safety != SafetyState.normal and not isinstance(action, (ResetStop, StopMotion)):
            self._result(cmd, RobotOutcome.refused, f"the robot is in {state.safety.value}; send reset_stop first")
            return
        try:
            safety.check(self.settings.safety, action, state.tcp_pose,
                         self.servo_target if self.stream_kind == "servo" else None, periods)
        except safety.Refusal as exc:
            self._result(cmd, RobotOutcome.refused, str(exc))
            if isinstance(action, STREAMS) and self.stream_kind is not None:
                self._stop_motion(2.0, f"stream stopped: {exc}")
            return
        try:
            self._dispatch(cmd)
        except BackendRefused as exc:
            self._result(cmd, RobotOutcome.failed, str(exc))
        except BackendUnavailable as exc:  # the sender must hear of it; the worker loop then reconnects
            self._result(cmd, RobotOutcome.failed, f"connection to the robot lost: {exc}")
            raise

    def _dispatch(self, cmd: RobotCommand) -> None:
        a, b = cmd.action, self.backend
        if isinstance(a, (MovePath, MoveTo)):
            if self.active is not None or self.stream_kind is not None:
                self._stop_motion(self.settings.safety.max_acceleration_mps2, f"replaced by {cmd.command_id}")
            if isinstance(a, MovePath):
                b.move_path([(w.pose, w.blend_m) for w in a.waypoints], a.speed_mps, a.acceleration_mps2, a.process)
            else:
                b.move_to(a.pose, a.speed_mps, a.acceleration_mps2)
            self.active, self.last_waypoint = cmd, None
            self._result(cmd, RobotOutcome.accepted)
        elif isinstance(a, ServoTo):
            self._take_stream(cmd, "servo")
            b.servo(a.pose, a.period_s, a.lookahead_s, a.gain)
        elif isinstance(a, Jog):
            self._take_stream(cmd, "jog")
            b.jog(a.twist, a.acceleration_mps2)
        elif isinstance(a, JogJoint):
            self._take_stream(cmd, "jog_joint")
            b.jog_joint(a.speeds, a.acceleration_rads2)
        elif isinstance(a, StopMotion):
            self._stop_motion(a.deceleration_mps2, f"stopped by {cmd.command_id}")
            self._result(cmd, RobotOutcome.done)
        elif isinstance(a, SetSpeedFraction):
            b.set_speed_fraction(a.fraction)
            self._result(cmd, RobotOutcome.done)
        elif isinstance(a, SetTcp):
            b.set_tcp(a.X_flange_tcp)
            self._result(cmd, RobotOutcome.done)
        elif isinstance(a, ResetStop):
            detail = b.reset_stop()
            self.latch.unlink(missing_ok=True)
            self.estop.clear()
            self.estop_reason = ""
            self.last_state = b.state()
            self._result(cmd, RobotOutcome.done, detail)

    def _take_stream(self, cmd: RobotCommand, kind: str) -> None:
        if self.active is not None:
            self._stop_motion(self.settings.safety.max_acceleration_mps2, f"replaced by a {kind} stream")
        if self.stream_kind is None:
            self._result(cmd, RobotOutcome.accepted, f"{kind} stream started")
        self.stream_kind, self.stream_seen = kind, time.monotonic()
        self.servo_target = cmd.action.pose if kind == "servo" else None

    def _stop_motion(self, deceleration: float, reason: str) -> None:
        self.backend.stop(deceleration)
        if self.active is not None:
            self._result(self.active, RobotOutcome.stopped, reason)
            self.active = None
        self.stream_kind = None

    def _watch(self, now: float) -> None:
        if self.stream_kind is not None:
            if now - self.stream_seen > self.settings.safety.watchdog_s:
                kind = self.stream_kind
                self.backend.stop(self.settings.safety.max_acceleration_mps2)
                self.stream_kind = None
                log.warning("%s stream quiet for %.2f s: robot stopped", kind, now - self.stream_seen)
                self.bus.publish(topics.ROBOT_RESULT, RobotResult(
                    command_id="watchdog", kind=kind, outcome=RobotOutcome.stopped,
                    detail=f"no {kind} target for {self.settings.safety.watchdog_s:g} s: stopped"))
            elif self.stream_kind in ("jog", "jog_joint") and self.last_state is not None and safety.leaving_box(
                    self.settings.safety, self.last_state.tcp_pose, self.last_state.tcp_speed):
                self._stop_motion(self.settings.safety.max_acceleration_mps2, "jog reached the workspace box")
        if self.active is not None:
            waypoint = self.backend.progress()
            state = self.backend.state()
            self.last_state = state
            if state.safety != SafetyState.normal:
                self._result(self.active, RobotOutcome.failed, f"the robot went into {state.safety.value}")
                self.active = None
            elif waypoint is None:
                self._result(self.active, RobotOutcome.done)
                self.active = None
            elif waypoint != self.last_waypoint:
                self.last_waypoint = waypoint
                self._result(self.active, RobotOutcome.progress, waypoint=waypoint)
