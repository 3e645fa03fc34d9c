"""The teleoperation mode: "lock" registers the palm the teleoperation camera sees and the TCP; from then
on the hand's offset drives the robot through the bridge (a servo stream at the controller's rate in the
position law, a jog in the rate law, a joint jog in joint mode) until "unlock", "stop", "home", the hand
is lost, its stream stalls, the e-stop, or the FSM or the broker goes away: each stops the robot, and the
user must lock again. The sub-state (unlocked / translating / rotating / joint) is the FSM's."""

from __future__ import annotations

import logging
import threading
import time

import numpy as np

from services.teleop.config import TeleopSettings
from services.teleop.control import Lock, PalmFilter, Ramp, Teleoperator
from shared import poses, topics
from shared.bus import Bus
from shared.commands import AXIS_COMMANDS, Command, Mode, ServiceEvent, TeleoperationState
from shared.messages import (
    Availability,
    EmergencyStop,
    HandPosition,
    Jog,
    JogJoint,
    SafetyState,
    ServiceStatus,
    ServoTo,
    StopMotion,
    TeleopMotion,
    TeleopStatus,
    TrackingState,
)
from shared.mode_service import ModeService
from shared.robot_client import RobotClient, RobotFuture

log = logging.getLogger(__name__)

DRIVING = (TeleoperationState.translating, TeleoperationState.rotating, TeleoperationState.joint)


class TeleopService(ModeService):
    mode = Mode.teleoperation

    def __init__(self, settings: TeleopSettings, bus: Bus):
        super().__init__(bus)
        self.settings = settings
        self.robot = RobotClient(bus)
        self.control = Teleoperator(settings)
        self.filter = PalmFilter(settings.filter)
        self.axes = "xyz"
        self.joint: int | None = None
        self.anchor: Lock | None = None  # set while the hand drives the robot
        self.anchor_motion = TeleopMotion.translation  # what the anchor was made for
        self.ramp: Ramp | None = None
        self.stream: RobotFuture | None = None
        self.p_hand: np.ndarray | None = None  # filtered palm, camera frame; None while not measured
        self.hand: HandPosition | None = None
        self.hand_seen = 0.0  # time.monotonic() of the latest palm message
        self.hand_origin = 0.0  # UNIX time the latest used camera frame arrived (commands carry it)
        self.last_frame_stamp: float | None = None
        self.detail = ""
        self.stopping = threading.Event()
        self.locked = threading.Event()  # the stream loop idles without it
        self.thread = threading.Thread(target=self._stream_loop, daemon=True, name="teleop-stream")
        bus.subscribe(topics.HAND, self._on_hand, publisher="vision_teleop")
        bus.subscribe(topics.ESTOP, self._on_estop)
        bus.subscribe(topics.STATUS, self._on_fsm_status, publisher="fsm")

    def start(self) -> None:
        self._publish_status()
        self.thread.start()

    def stop(self) -> None:
        with self.lock:
            self._halt(None, "the teleoperation service stopped")
        self.stopping.set()
        self.thread.join(2.0)

    # ---- what the hand drives -------------------------------------------------------------------------------

    @property
    def motion(self) -> TeleopMotion:
        if self.sub_state is TeleoperationState.rotating:
            return TeleopMotion.rotation
        return TeleopMotion.joint if self.sub_state is TeleoperationState.joint else TeleopMotion.translation

    def _rebase(self) -> None:
        """Make where the hand is now and the pose commanded now the new origin: switching the motion or the
        axes never jumps the robot."""
        if self.anchor is None:
            return
        if self.p_hand is None:  # no measurement to start from: stop here, the user locks again
            self._halt(ServiceEvent.command_failed,
                       "the hand was not seen when the motion changed: say 'lock hand' again")
            return
        X_now = self.ramp.X_now if self.ramp is not None else self.anchor.X_base_tcp
        self.anchor, self.anchor_motion = Lock(self.p_hand.copy(), X_now.copy()), self.motion
        self.ramp = Ramp(X_now.copy())

    # ---- FSM commands -------------------------------------------------------------------------------------

    def on_command(self, cmd) -> None:
        c = cmd.command
        if c is Command.lock:
            self._lock()
        elif c in (Command.unlock, Command.stop, Command.home, Command.teleoperation_mode):
            self._halt(None, {Command.unlock: "unlocked", Command.stop: "stopped", Command.home: "left teleoperation",
                              Command.teleoperation_mode: ""}[c])
            if c is Command.teleoperation_mode:
                self.axes, self.joint = "xyz", None
        elif c is Command.switch:
            self.joint = None
            self.detail = f"{self.motion.value}: move your hand"
        elif c in AXIS_COMMANDS:
            self.axes = AXIS_COMMANDS[c]
            self._rebase()
            self.detail = f"axes {self.axes}"
        elif c is Command.joint:
            self.joint = int(cmd.slots["value"])
            self.detail = f"joint {self.joint}: move your hand to the right or left"
        self._publish_status()

    def _lock(self) -> None:
        hand, state = self.hand, self.robot.state
        why = None
        if hand is None or hand.tracking is not TrackingState.tracked or self.p_hand is None \
                or time.monotonic() - self.hand_seen > self.settings.stall_s:
            why = "no hand in view of the teleoperation camera: hold your hand up, then say 'lock hand'"
        elif state is None or not state.connected:
            why = "no robot connected: is the robot bridge running?"
        elif state.safety is not SafetyState.normal:
            why = f"the robot is in {state.safety.value}: release it first"
        elif state.moving:
            why = "the robot is moving: wait for it to stop"
        if why is not None:
            self.detail = why
            log.warning("lock refused: %s", why)
            self.event(ServiceEvent.command_failed, why)
            return
        X_base_tcp = poses.to_matrix(state.tcp_pose)
        self.anchor, self.ramp, self.stream = Lock(self.p_hand.copy(), X_base_tcp), Ramp(X_base_tcp), None
        self.anchor_motion = self.motion
        self.locked.set()
        self.detail = "locked: move your hand"
        log.info("locked at the palm %s, TCP %s", np.round(self.p_hand, 4).tolist(),
                 np.round(X_base_tcp[:3, 3], 4).tolist())

    def _end_stream(self) -> None:
        if self.stream is not None:
            self.robot.send(StopMotion(deceleration_mps2=self.settings.rate.jog_acceleration_mps2 * 4))
            self.stream = None

    def _halt(self, event: ServiceEvent | None, why: str) -> None:
        """Stop the robot and forget the lock; `event` tells the FSM (None: it asked for this itself)."""
        was_driving = self.anchor is not None
        if self.stream is not None or was_driving:
            self.robot.send(StopMotion(deceleration_mps2=2.0))
        self.anchor, self.ramp, self.stream = None, None, None
        self.locked.clear()
        self.detail = why
        if was_driving:
            log.info("teleoperation stopped: %s", why)
            if event is not None and self.sub_state in DRIVING:
                self.event(event, why)
        self._publish_status()

    # ---- inputs -----------------------------------------------------------------------------------------------

    def _on_hand(self, msg: HandPosition, _topic: str) -> None:
        with self.lock:
            self.hand, self.hand_seen = msg, time.monotonic()
            if msg.tracking is TrackingState.lost or msg.p_camera is None:
                self.p_hand = None
                self.filter.reset()
                if self.anchor is not None:
                    self._halt(ServiceEvent.hand_lost, "the hand left the view: say 'lock hand' again")
                return
            if msg.tracking is TrackingState.predicted:  # no measurement: hold still
                self.p_hand = None
                if self.ramp is not None:
                    self.ramp.hold()
                return
            p, lost = self.filter.step(msg.frame_stamp, msg.p_camera)
            if lost:
                self.p_hand = None
                if self.anchor is not None:
                    self._halt(ServiceEvent.hand_lost, "the hand position jumped: say 'lock hand' again")
                return
            if p is None:
                return  # a one-frame jump is not followed
            period = (msg.frame_stamp - self.last_frame_stamp) if self.last_frame_stamp is not None else 1 / 30
            self.last_frame_stamp, self.p_hand = msg.frame_stamp, p
            self.hand_origin = msg.header.stamp - msg.latency_s
            if self.anchor is not None and self.settings.law == "position" \
                    and self.anchor_motion is not TeleopMotion.joint:
                X_goal = self.control.target(self.anchor, p, self.anchor_motion is TeleopMotion.rotation, self.axes)
                self.ramp.retarget(X_goal, time.monotonic(), float(np.clip(period, 1 / 90, 0.1)))

    def _on_estop(self, msg: EmergencyStop, _topic: str) -> None:
        with self.lock:
            self._halt(ServiceEvent.command_failed, f"emergency stop: {msg.reason}")

    def _on_fsm_status(self, msg: ServiceStatus, _topic: str) -> None:
        if msg.availability is Availability.offline:
            with self.lock:
                self._halt(None, "the FSM went offline: the robot was stopped")

    def on_sub_state(self) -> None:
        """The FSM's state comes before its forwarded command: a new motion is taken from here on, from where
        the hand and the robot are (a servo stream becoming a jog, or back, is a new stream)."""
        if self.sub_state not in DRIVING:
            if self.anchor is not None:
                self._halt(None, "unlocked")
        elif self.anchor is not None and self.motion is not self.anchor_motion:
            self._end_stream()
            self._rebase()

    def _on_stream_ended(self, stream: RobotFuture) -> None:
        with self.lock:
            if stream is self.stream and self.anchor is not None:
                result = stream.result()
                self._halt(ServiceEvent.command_failed, f"the robot bridge ended the stream: {result.detail}")

    # ---- the stream -------------------------------------------------------------------------------------------

    def _stream_loop(self) -> None:
        period = 1.0 / self.settings.stream_hz
        jog_every = max(1, round(self.settings.stream_hz / self.settings.jog_hz))
        next_t, tick, last_status = time.monotonic(), 0, 0.0
        while not self.stopping.is_set():
            if not self.locked.is_set():  # nothing to stream: wake for the status only
                self.locked.wait(1.0 / self.settings.status_hz)
                next_t = time.monotonic()
            next_t += period
            delay = next_t - time.monotonic()
            if delay > 0:
                self.stopping.wait(delay)
            elif delay < -period:
                next_t = time.monotonic()  # fell behind: go on from now, never a burst of stale targets
            now = time.monotonic()
            tick += 1
            with self.lock:
                if self.anchor is not None:
                    self._tick(now, period, tick % jog_every == 0)
                if now - last_status >= 1.0 / self.settings.status_hz:
                    last_status = now
                    self._publish_status()

    def _tick(self, now: float, period: float, jog_now: bool) -> None:
        if not self.bus.connected:
            self._halt(ServiceEvent.command_failed, "the connection to the broker was lost: say 'lock hand' again")
            return
        if now - self.hand_seen > self.settings.stall_s:
            self._halt(ServiceEvent.hand_lost,
                       f"no palm position for {now - self.hand_seen:.2f} s: say 'lock hand' again")
            return
        limits, motion = self.settings.limits, self.anchor_motion
        p_hand = self.p_hand if now - self.hand_seen <= self.settings.hold_s else None
        if motion is TeleopMotion.joint:
            if jog_now and self.joint is not None:
                self._send(JogJoint(speeds=tuple(self.control.joint_speeds(self.anchor, p_hand, self.joint)),
                                    acceleration_rads2=self.settings.joint.acceleration_rads2))
        elif self.settings.law == "rate":
            if jog_now:
                twist = self.control.twist(self.anchor, p_hand, motion is TeleopMotion.rotation, self.axes)
                self._send(Jog(twist=tuple(twist), acceleration_mps2=self.settings.rate.jog_acceleration_mps2))
        else:
            state = self.robot.state
            # the lead is measured from where the robot last said it was; a report older than the limit says too
            # little (the robot may have gone on): the target stays where it was until a newer one comes
            if state is not None and state.connected and state.tcp_pose \
                    and time.time() - state.header.stamp <= limits.robot_state_max_age_s:
                self.ramp.at(now, period, limits.max_speed_mps, limits.max_angular_speed_rads,
                             np.asarray(state.tcp_pose[:3]), limits.max_lead_m)
            self._send(ServoTo(pose=self.ramp.pose6(), period_s=period, lookahead_s=self.settings.servo_lookahead_s,
                               gain=self.settings.servo_gain))

    def _send(self, action) -> None:
        new = self.stream is None
        self.stream = self.robot.stream(self.stream, action, origin_stamp=self.hand_origin or None)
        if new:
            self.stream.add_done_callback(self._on_stream_ended)

    # ---- status -----------------------------------------------------------------------------------------------

    def _publish_status(self) -> None:
        lock, p = self.anchor, self.p_hand
        offset_teleopcam = offset_base = None
        if lock is not None and p is not None:
            offset_teleopcam, offset_base = self.control.offsets(lock, p)
        law = self.settings.law
        gain = (self.settings.position.gain if law == "position" else self.settings.rate.speed_per_m)
        self.bus.publish(topics.TELEOP_STATUS, TeleopStatus(
            locked=lock is not None, driving=self.stream is not None and not self.stream.done(), law=law,
            motion=self.motion, axes=self.axes, joint=self.joint if self.motion is TeleopMotion.joint else None,
            gain=gain, p_lock_camera=_vec(lock.p_hand_teleopcam) if lock else None,
            box_half_m=self.settings.position.dead_zone_m if law == "position" else self.settings.rate.box_half_m,
            offset_camera=_vec(offset_teleopcam), offset_base=_vec(offset_base), detail=self.detail))


def _vec(v) -> tuple[float, float, float] | None:
    return None if v is None else tuple(float(x) for x in v)
