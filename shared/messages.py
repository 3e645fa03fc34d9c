"""Pydantic models of every MQTT payload: the single source of truth of the wire format.

Every message carries a Header. The bus fills it in when it publishes, so code builds messages without one.
docs/asyncapi.yaml is generated from these models (python -m shared.asyncapi).
"""

from __future__ import annotations

import time
from enum import StrEnum
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from shared.commands import Command, Mode, ServiceEvent

WIRE = ConfigDict(extra="forbid", allow_inf_nan=False)
"""Every model on the wire: unknown fields refused, numbers finite (the bus also validates strictly: no
booleans or strings for numbers)."""

SCHEMA_VERSION = 1
"""Major version of the payload schema. A receiver refuses any other major version."""

ServiceName = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]{0,31}$")]
SlotValue = float | int | str

# Geometry on the wire (inside, poses are shared/poses.py's 4x4 matrices; these are the edge encodings).
Vec3 = tuple[float, float, float]
"""A point or direction, m."""
Pose6 = tuple[float, float, float, float, float, float]
"""A pose X_a_b as UR writes it: x, y, z (m) and a rotation vector (rad); the frame a is the field's name."""
Joints6 = tuple[float, float, float, float, float, float]
"""The six joint angles of the arm, base to wrist 3, rad."""
Twist6 = tuple[float, float, float, float, float, float]
"""A TCP velocity in the base frame: vx, vy, vz (m/s) and ωx, ωy, ωz (rad/s)."""
Slots = dict[Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]{0,31}$")], SlotValue]


class Header(BaseModel):
    model_config = WIRE

    schema_version: int = Field(SCHEMA_VERSION, description="Major schema version of the payload.")
    source: str = Field("", description="Service that published the message.")
    seq: int = Field(0, ge=0, description="Per-publisher sequence number, increasing by one per message.")
    stamp: float = Field(0.0, ge=0, description="Publication time, UNIX seconds.")

    @field_validator("schema_version")
    @classmethod
    def _known_version(cls, v: int) -> int:
        if v != SCHEMA_VERSION:
            raise ValueError(f"schema_version {v} is not supported (this service speaks {SCHEMA_VERSION})")
        return v


class Message(BaseModel):
    """Base of every payload: strict (unknown fields are refused) and headed."""

    model_config = WIRE

    header: Header = Field(default_factory=Header)


# ---- every service ---------------------------------------------------------------------------------


class Availability(StrEnum):
    online = "online"
    offline = "offline"


class ServiceStatus(Message):
    """Retained; the broker publishes `offline` as the last will when a service dies."""

    service: ServiceName
    availability: Availability
    detail: str = ""


class Heartbeat(Message):
    service: ServiceName
    uptime_s: float = Field(ge=0)
    handled: int = Field(0, ge=0, description="Messages handled since start.")
    errors: int = Field(0, ge=0, description="Messages refused or failed since start.")


class ErrorReport(Message):
    """Published by a service on its own error topic when it refuses a message it received."""

    service: ServiceName
    topic: str = Field(description="Topic of the refused message.")
    reason: str
    payload_excerpt: str = Field("", max_length=256)
    stamp: float = Field(default_factory=time.time)


# ---- intents and the main state machine ------------------------------------------------------------


class IntentSource(StrEnum):
    voice = "voice"
    gui = "gui"
    keyboard = "keyboard"


class Intent(Message):
    """A user's command, from whichever input heard it."""

    command: Command
    slots: Slots = Field(default_factory=dict, description="e.g. {'value': 50, 'unit': 'percent'}")
    source: IntentSource
    confidence: float = Field(1.0, ge=0.0, le=1.0)
    text: str = Field("", max_length=500, description="What was heard or typed, for the GUI.")
    given_at: float | None = Field(None, ge=0, description=(
        "UNIX time the person gave the command: when the speech started, or the key press or click. Teaching "
        "cuts splines and takes points at this time, not when the intent arrives. None: the header's stamp."))
    given_until: float | None = Field(None, ge=0, description="UNIX time the speech ended (None: given_at).")

    @property
    def given(self) -> float:
        return self.header.stamp if self.given_at is None else self.given_at


class FsmState(Message):
    """Retained: where the main controller is and what it accepts now."""

    mode: Mode
    sub_state: str = Field(description="The active mode's sub-state; equals the mode name in idle.")
    allowed_commands: list[Command]
    last_command: Command | None = None
    since: float = Field(description="When this state was entered, UNIX seconds.")
    note: str = Field("", max_length=500, description=(
        "Why the FSM last moved on its own (a service's report, a wait that timed out), for the user."))


class CommandHelp(BaseModel):
    model_config = WIRE

    command: Command
    phrases: list[str]
    description: str


class Outcome(StrEnum):
    accepted = "accepted"
    rejected = "rejected"
    help = "help"


class IntentResult(Message):
    """The FSM's answer to every intent: accepted, rejected with a reason, or the help list."""

    intent: Intent
    outcome: Outcome
    reason: str = ""
    mode: Mode
    sub_state: str
    help: list[CommandHelp] = Field(default_factory=list)


class ModeCommand(Message):
    """An accepted command forwarded by the FSM to the service of the mode it belongs to."""

    mode: Mode
    command: Command
    slots: Slots = Field(default_factory=dict)
    sub_state: str = Field(description="The mode's sub-state after the FSM's transition.")
    intent_source: IntentSource
    intent_seq: int = Field(ge=0, description="Header seq of the intent, to correlate replies.")
    given_at: float = Field(ge=0, description="UNIX time the person gave the command (the intent's given_at).")


class ModeEvent(Message):
    """A mode service reports something that changes the FSM's sub-state (e.g. tracking lost)."""

    mode: Mode
    event: ServiceEvent
    detail: str = ""


# ---- vision ----------------------------------------------------------------------------------------


class TrackingState(StrEnum):
    tracked = "tracked"
    predicted = "predicted"  # bridged over a short dropout by the Kalman filter
    lost = "lost"


class FingertipPose(Message):
    """The index fingertip at camera rate (QoS 0). Positions in metres."""

    camera: str = Field(description="Camera serial number.")
    frame_number: int = Field(ge=0)
    frame_stamp: float = Field(description="Camera timestamp of the frame, s.")
    captured_at: float = Field(ge=0, description=(
        "UNIX time the frame arrived from the camera: the clock commands are given on (Intent.given_at)."))
    tracking: TrackingState
    in_target_frame: bool = Field(description="False: no valid marker pose, p_target is absent.")
    p_target: Vec3 | None = Field(None, description="Fingertip in the marker (target) frame, finger offset applied.")
    rvec_target: Vec3 | None = Field(None, description="Finger direction (landmark 7 → 8) as the Rodrigues vector "
                                                       "of the rotation taking the target z axis onto it.")
    p_camera: Vec3 | None = Field(None, description="Fingertip in the camera frame, before the finger offset.")
    confidence: float = Field(ge=0, le=1)
    latency_s: float = Field(ge=0, description="Frame arrival to publication.")
    user: str = Field(description="Finger calibration profile in use.")


class MarkerStatus(Message):
    """Retained: the target frame the vision service uses."""

    camera: str
    detected: bool = Field(description="Marker seen in the latest frame.")
    valid: bool = Field(description="A target frame is in force (possibly held after the marker was hidden).")
    X_camera_target: Pose6 | None = Field(None, description="The target frame in the camera frame.")
    reprojection_px: float = Field(0.0, ge=0)
    views_averaged: int = Field(0, ge=0)


class CameraState(StrEnum):
    starting = "starting"
    streaming = "streaming"
    stalled = "stalled"
    disconnected = "disconnected"
    ended = "ended"  # a recording reached its end


class CameraStatus(Message):
    """Retained: the camera behind a vision service."""

    camera: str = Field(description="Serial number, or the recording's path.")
    state: CameraState
    detail: str = ""
    fps: float = Field(0.0, ge=0)


class PreviewImage(Message):
    """Reduced-rate annotated view for the GUI (QoS 0): landmarks, marker axes, the path so far."""

    frame_number: int = Field(ge=0)
    captured_at: float = Field(ge=0, description="UNIX time the frame arrived from the camera.")
    width: int = Field(gt=0)
    height: int = Field(gt=0)
    jpeg_base64: str


class HandPosition(Message):
    """Teleoperation camera: the palm centre in that camera's frame (QoS 0)."""

    camera: str
    frame_number: int = Field(ge=0)
    frame_stamp: float = Field(0.0, description="Camera timestamp of the frame, s (the camera's own clock).")
    tracking: TrackingState
    p_camera: Vec3 | None = Field(None, description="Palm centre in the teleoperation camera's frame, m.")
    latency_s: float = Field(ge=0, description="Frame arrival to publication: the frame arrived at "
                                              "header.stamp − latency_s.")


class CalibrationResult(Message):
    """Outcome of a per-user finger calibration."""

    user: str
    ok: bool
    reason: str = ""
    offset_finger_mm: Vec3 | None = Field(None, description=(
        "The offset across the camera's ray to the fingertip: along the finger, across it, up."))
    along_ray_mm: float = Field(0.0, description=(
        "The offset along the camera's ray to the fingertip (negative: toward the camera), applied along each "
        "point's own ray."))
    samples: int = Field(0, ge=0)
    residual_mm: float = Field(0.0, ge=0)


# ---- voice -----------------------------------------------------------------------------------------


class UtteranceOutcome(StrEnum):
    intent = "intent"  # an intent was sent
    rejected = "rejected"  # not understood, not allowed now, out of range: the user is asked to repeat
    confirm = "confirm"  # a destructive command waits for yes / no
    cancelled = "cancelled"


class Utterance(Message):
    """Every utterance the voice service heard, for the GUI's 'commands heard'."""

    text: str = Field(max_length=500, description="The transcript.")
    outcome: UtteranceOutcome
    command: Command | None = None
    slots: Slots = Field(default_factory=dict)
    confidence: float = Field(ge=0, le=1)
    reason: str = ""
    engine: str
    latency_s: float = Field(ge=0, description="End of speech to publication.")


class TalkButton(Message):
    """Push-to-talk from the GUI or the keyboard: the voice service listens while pressed."""

    pressed: bool


# ---- robot -----------------------------------------------------------------------------------------


class SafetyState(StrEnum):
    normal = "normal"
    protective_stop = "protective_stop"
    emergency_stop = "emergency_stop"


class RobotState(Message):
    """The robot as the bridge sees it, at a steady rate (QoS 0)."""

    backend: str
    connected: bool
    safety: SafetyState = SafetyState.normal
    program_running: bool = False
    moving: bool = False
    q: Joints6 | None = Field(None, description="Joint angles, rad.")
    tcp_pose: Pose6 | None = Field(None, description="X_base_tcp as a pose.")
    tcp_speed: Twist6 | None = Field(None, description="TCP twist in the base frame, m/s and rad/s.")
    speed_fraction: float = Field(1.0, ge=0, le=1)
    active_command: str = ""
    detail: str = ""


class RobotLink(StrEnum):
    """The bridge's connection to the robot controller (as VDA 5050 says it)."""

    online = "online"
    offline = "offline"  # closed on purpose (the bridge stopped cleanly)
    broken = "broken"  # lost or unreachable; the bridge keeps trying


class RobotConnection(Message):
    """Retained: whether the bridge reaches its robot, and why not."""

    backend: str
    link: RobotLink
    detail: str = ""


class Waypoint(BaseModel):
    model_config = WIRE

    pose: Pose6
    blend_m: float = Field(0.0, ge=0, le=0.5, description="Blend radius at this waypoint (0 = stop here).")


class MovePath(BaseModel):
    """Linear moves through waypoints (movel, or process-speed movep), blended where a radius is given."""

    model_config = WIRE
    kind: Literal["move_path"] = "move_path"
    waypoints: list[Waypoint] = Field(min_length=1, max_length=2000)
    speed_mps: float = Field(gt=0, le=3.0)
    acceleration_mps2: float = Field(gt=0, le=15.0)
    process: bool = Field(False, description="movep: constant tool speed through the blends.")


class MoveTo(BaseModel):
    model_config = WIRE
    kind: Literal["move_to"] = "move_to"
    pose: Pose6
    speed_mps: float = Field(gt=0, le=3.0)
    acceleration_mps2: float = Field(gt=0, le=15.0)


class ServoTo(BaseModel):
    """One target of a servo stream (teleoperation); the stream must keep coming or the watchdog stops it."""

    model_config = WIRE
    kind: Literal["servo"] = "servo"
    pose: Pose6
    period_s: float = Field(0.008, ge=0.002, le=0.2)
    lookahead_s: float = Field(0.1, ge=0.03, le=0.2)
    gain: float = Field(300.0, ge=100, le=2000)


class JogJoint(BaseModel):
    """Joint speeds (rad/s, base to wrist 3); repeated while jogging, like Jog."""

    model_config = WIRE
    kind: Literal["jog_joint"] = "jog_joint"
    speeds: Joints6
    acceleration_rads2: float = Field(1.0, gt=0, le=10.0)


class Jog(BaseModel):
    """A TCP twist in the base frame; repeated while jogging (the watchdog stops a quiet stream)."""

    model_config = WIRE
    kind: Literal["jog"] = "jog"
    twist: Twist6
    acceleration_mps2: float = Field(0.5, gt=0, le=5.0)


class StopMotion(BaseModel):
    model_config = WIRE
    kind: Literal["stop"] = "stop"
    deceleration_mps2: float = Field(2.0, gt=0, le=15.0)


class SetSpeedFraction(BaseModel):
    model_config = WIRE
    kind: Literal["speed_fraction"] = "speed_fraction"
    fraction: float = Field(ge=0.0, le=1.0)


class SetTcp(BaseModel):
    model_config = WIRE
    kind: Literal["set_tcp"] = "set_tcp"
    X_flange_tcp: Pose6


class ResetStop(BaseModel):
    """Release a protective stop (after the cause is gone) and restart the control program."""

    model_config = WIRE
    kind: Literal["reset_stop"] = "reset_stop"


RobotAction = Annotated[MovePath | MoveTo | ServoTo | Jog | JogJoint | StopMotion | SetSpeedFraction | SetTcp
                        | ResetStop, Field(discriminator="kind")]


class RobotCommand(Message):
    """A command for the robot bridge, the only door to a robot."""

    command_id: str = Field(min_length=1, max_length=64, description="Every target of a stream carries the "
                                                                     "stream's id.")
    action: RobotAction
    origin_stamp: float | None = Field(None, ge=0, description="UNIX time of the observation this command answers "
                                                               "(a camera frame's arrival), for latency.")


class RobotOutcome(StrEnum):
    accepted = "accepted"  # started (moves report done later)
    progress = "progress"
    done = "done"
    refused = "refused"  # failed a check before anything moved
    failed = "failed"  # the robot could not finish it (protective stop, lost connection)
    stopped = "stopped"  # halted by a stop, the watchdog or the emergency stop

    @property
    def is_final(self) -> bool:
        """Nothing more comes for the command after this outcome."""
        return self not in (RobotOutcome.accepted, RobotOutcome.progress)


class RobotResult(Message):
    command_id: str
    kind: str
    outcome: RobotOutcome
    detail: str = ""
    waypoint: int | None = Field(None, ge=0, description="Index of the waypoint the path heads for.")


class EmergencyStop(Message):
    """Any service (or button) may publish it; the bridge stops the robot at once, whatever it is doing."""

    reason: str = Field(max_length=200)


# ---- teleoperation ---------------------------------------------------------------------------------


class TeleopMotion(StrEnum):
    translation = "translation"
    rotation = "rotation"
    joint = "joint"


class TeleopStatus(Message):
    """Retained: what the teleoperation does with the hand now (the GUI draws the box and the offset)."""

    locked: bool
    driving: bool = Field(description="Commands are streaming to the robot.")
    law: Literal["position", "rate"]
    motion: TeleopMotion
    axes: str = Field(pattern="^x?y?z?$", description="Base-frame axes the hand moves, e.g. 'xy'.")
    joint: int | None = Field(None, ge=1, le=6, description="Joint mode: the joint the hand turns.")
    gain: float = Field(gt=0)
    p_lock_camera: Vec3 | None = Field(None, description="Where the hand was locked, teleop camera frame, m.")
    box_half_m: float = Field(ge=0, description="Half edge of the dead-zone box around the locked hand.")
    offset_camera: Vec3 | None = Field(None, description="The hand from where it was locked, camera frame, m.")
    offset_base: Vec3 | None = Field(None, description="That offset mapped to the base frame, m.")
    detail: str = ""


# ---- hand-eye calibration -------------------------------------------------------------------------


class CaptureRequest(Message):
    request_id: str = Field(min_length=1, max_length=64)


class CameraFrame(Message):
    """A lossless still of the robot-mounted camera with its intrinsics (K row-major, no distortion)."""

    request_id: str
    width: int = Field(gt=0)
    height: int = Field(gt=0)
    K: tuple[float, float, float, float, float, float, float, float, float]
    png_base64: str


class SimulatorStatus(Message):
    """The simulated controller's clock against the wall clock: cycles it computed late (to catch up after
    the process was held up) and time it gave up after a stall."""

    rate_hz: float = Field(gt=0)
    cycles: int = Field(ge=0, description="Control cycles computed since start.")
    sim_time_s: float = Field(ge=0, description="Simulated time: cycles / rate, the RTDE timestamp.")
    late_cycles: int = Field(ge=0, description="Cycles computed more than one cycle after their wall-clock time.")
    worst_lag_s: float = Field(ge=0, description="The furthest the loop has been behind the wall clock.")
    skipped_s: float = Field(ge=0, description="Wall time given up after stalls longer than the catch-up limit.")
    rtde_clients: int = Field(ge=0, description="RTDE clients receiving data packages now.")


class HandEyeStart(Message):
    """Start a hand-eye calibration; `views` rotation-rich poses around the board."""

    views: int = Field(15, ge=5, le=60)


class HandEyeMethod(BaseModel):
    model_config = WIRE

    method: str
    X_tcp_camera: Pose6
    residual_mm: float = Field(ge=0, description="RMS spread of the board pose in the base frame over views.")
    residual_deg: float = Field(ge=0)
    agrees: bool = Field(description="Within tolerance of the methods' consensus.")


class HandEyeResult(Message):
    ok: bool
    reason: str = ""
    views_used: int = Field(0, ge=0)
    views_rejected: int = Field(0, ge=0)
    methods: list[HandEyeMethod] = Field(default_factory=list)
    chosen: str = ""
    X_tcp_camera: Pose6 | None = None
    X_base_target: Pose6 | None = None
    base_target_spread_mm: float = Field(0.0, ge=0)
    saved_to: str = ""
    progress: str = ""


# ---- teaching and playback -----------------------------------------------------------------------


class ObjectView(BaseModel):
    """A taught object as the GUI shows it (target frame, m)."""

    model_config = WIRE

    kind: Literal["point", "spline"]
    points: list[Vec3] = Field(description="The point, or the spline's robot waypoints.")
    raw_points: int = Field(0, ge=0, description="Frames recorded (splines).")


class TeachingProgress(Message):
    """Retained: the program being taught, its objects, and the answer to the latest command."""

    program: str
    version: int = Field(0, ge=0)
    sub_state: str
    objects: list[ObjectView] = Field(default_factory=list)
    command: Command | None = None
    ok: bool = True
    feedback: str = ""


class PlaybackProgress(Message):
    """Retained: the loaded program, its parameters, and how far the robot is."""

    program: str = ""
    version: int = Field(0, ge=0)
    sub_state: str
    speed_mps: float = Field(0.0, ge=0)
    acceleration_mps2: float = Field(0.0, ge=0)
    blend_m: float = Field(0.0, ge=0)
    motion: str = "linear"
    waypoints: int = Field(0, ge=0)
    waypoint: int | None = None
    path_base: list[Vec3] = Field(default_factory=list, description="Dry run: the TCP path in the base frame.")
    code_dir: str = Field("", description="Where the robot code (URScript, KRL, RAPID, JSON, CSV) was written.")
    programs: list[str] = Field(default_factory=list, description=(
        "The saved programs' names: a spoken 'load <name>' is taken only for one of them."))
    command: Command | None = None
    ok: bool = True
    feedback: str = ""


class PlaybackParametersSet(Message):
    """From the GUI (when it is too noisy to speak): parameters in SI units, refused when out of range."""

    speed_mps: float | None = Field(None, gt=0)
    acceleration_mps2: float | None = Field(None, gt=0)
    blend_m: float | None = Field(None, ge=0)
    motion: Literal["linear", "process"] | None = None
