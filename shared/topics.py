"""Topic names, in one place: nocode/v1/{cell}/{service}/{kind}.

The cell segment lets several work cells share one broker without seeing each other; the service segment
is the publisher, which is what the broker's ACL keys on (account <cell>.<service> writes only below it).
Each Channel binds a topic kind to its payload model and delivery: the AsyncAPI document is made from these.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from shared import messages as m

ROOT = "nocode/v1"
ANY = "+"
_SEGMENT = re.compile(r"^[a-z0-9][a-z0-9_-]{0,31}$")


def check_segment(value: str, what: str) -> str:
    if not _SEGMENT.match(value):
        raise ValueError(f"{what} {value!r} is not a valid topic segment (lower-case letters, digits, _ and -)")
    return value


def topic(cell: str, service: str, kind: str) -> str:
    check_segment(cell, "cell")
    if service != ANY:
        check_segment(service, "service")
    return f"{ROOT}/{cell}/{service}/{kind}"


def parse(topic_name: str) -> tuple[str, str, str]:
    """(cell, service, kind) of a concrete topic."""
    parts = topic_name.split("/")
    if len(parts) != 5 or "/".join(parts[:2]) != ROOT:
        raise ValueError(f"{topic_name!r} is not a nocode topic")
    return parts[2], parts[3], parts[4]


@dataclass(frozen=True)
class Channel:
    kind: str
    model: type[m.Message]
    qos: int
    retain: bool
    publishers: tuple[str, ...]  # ("*",) = every service
    description: str
    momentary: bool = False  # a command: never retained, expires, refused when stale (shared/bus.py)

    def topic(self, cell: str, service: str) -> str:
        if self.publishers != ("*",) and service not in self.publishers:
            raise ValueError(f"{service!r} does not publish {self.kind!r} (publishers: {self.publishers})")
        return topic(cell, service, self.kind)

    def pattern(self, cell: str, service: str = ANY) -> str:
        """Subscription filter: from one publisher, or from any (`+`)."""
        return topic(cell, service, self.kind)


EVERY_SERVICE = ("*",)
INTENT_SOURCES = ("voice", "gui", "cli")
MODE_SERVICES = ("teaching", "teleop", "playback", "handeye")

STATUS = Channel("status", m.ServiceStatus, 1, True, EVERY_SERVICE,
                 "Retained online/offline of a service; `offline` is its last will.")
HEARTBEAT = Channel("heartbeat", m.Heartbeat, 0, False, EVERY_SERVICE,
                    "Periodic liveness and counters of a service.")
ERROR = Channel("error", m.ErrorReport, 1, False, EVERY_SERVICE,
                "A message the service refused (invalid JSON, schema, size) and why.")
INTENT = Channel("intent", m.Intent, 1, False, INTENT_SOURCES,
                 "A user's command from voice, the GUI or the keyboard.", momentary=True)
FSM_STATE = Channel("state", m.FsmState, 1, True, ("fsm",),
                    "Retained current mode, sub-state and the commands allowed in it.")
FSM_RESULT = Channel("result", m.IntentResult, 1, False, ("fsm",),
                     "The FSM's answer to each intent: accepted, rejected with a reason, or help.")
MODE_COMMAND = Channel("mode_command", m.ModeCommand, 1, False, ("fsm",),
                       "An accepted command forwarded to the active mode's service.", momentary=True)
MODE_EVENT = Channel("event", m.ModeEvent, 1, False, MODE_SERVICES,
                     "A mode service's report that changes the FSM's sub-state.")

FINGERTIP = Channel("fingertip", m.FingertipPose, 0, False, ("vision",),
                    "The index fingertip in the marker frame at camera rate.")
MARKER = Channel("marker", m.MarkerStatus, 1, True, ("vision",),
                 "Retained target frame (marker pose) in use.")
CAMERA = Channel("camera", m.CameraStatus, 1, True, ("vision", "vision_teleop"),
                 "Retained state of the camera behind a vision service.")
PREVIEW = Channel("preview", m.PreviewImage, 0, False, ("vision", "vision_teleop"),
                  "Annotated camera view at a reduced rate, for the GUI.")
HAND = Channel("hand", m.HandPosition, 0, False, ("vision_teleop",),
               "The palm centre in the teleoperation camera's frame.")
CALIBRATION = Channel("calibration", m.CalibrationResult, 1, False, ("vision",),
                      "Result of a per-user finger calibration.")

UTTERANCE = Channel("utterance", m.Utterance, 1, False, ("voice",),
                    "Every utterance heard: transcript, intent or rejection, confidence, latency.")
TALK = Channel("talk", m.TalkButton, 1, False, ("gui", "cli"),
               "Push-to-talk button state, when the voice service is set to push-to-talk.", momentary=True)

TELEOP_STATUS = Channel("teleop_status", m.TeleopStatus, 1, True, ("teleop",),
                        "Retained: locked hand, dead-zone box, offset, motion, axes, gain, whether it drives.")

ROBOT_CLIENTS = ("teleop", "playback", "handeye", "cli")
ROBOT_STATE = Channel("robot_state", m.RobotState, 0, False, ("robot_bridge",),
                      "The robot's joints, TCP pose, safety and program state at a steady rate.")
ROBOT_CONNECTION = Channel("robot_connection", m.RobotConnection, 1, True, ("robot_bridge",),
                           "Retained: online, offline (stopped cleanly) or broken (lost; reconnecting), with why.")
ROBOT_COMMAND = Channel("robot_command", m.RobotCommand, 1, False, ROBOT_CLIENTS,
                        "A motion or setting for the robot bridge (path, pose, servo, jog, stop, speed, TCP).",
                        momentary=True)
ROBOT_RESULT = Channel("robot_result", m.RobotResult, 1, False, ("robot_bridge",),
                       "What became of a robot command: accepted, progress, done, refused, failed, stopped.")
ESTOP = Channel("estop", m.EmergencyStop, 1, False, EVERY_SERVICE,
                "Emergency stop: the bridge stops the robot at once and refuses motion until a reset. Not "
                "momentary on purpose: a late or retained stop is still obeyed (stopping is always safe), and "
                "the bridge keeps the latch on disk across its restarts.")
CAPTURE = Channel("capture", m.CaptureRequest, 1, False, ("handeye",),
                  "Ask the robot-mounted camera for a still.", momentary=True)
ROBOT_CAMERA = Channel("robot_camera", m.CameraFrame, 1, False, ("sim_robot",),
                       "A lossless still of the robot-mounted camera, answering a capture request.")
SIM_STATUS = Channel("sim_status", m.SimulatorStatus, 1, True, ("sim_robot",),
                     "Retained, every second: the simulated controller's cycles, late cycles and stalls.")
HANDEYE_START = Channel("handeye_start", m.HandEyeStart, 1, False, ("cli",),
                        "Start a hand-eye calibration directly (the FSM's robot_calibration mode is the other way).",
                        momentary=True)
HANDEYE_RESULT = Channel("handeye_result", m.HandEyeResult, 1, True, ("handeye",),
                         "Retained: progress and result of the latest hand-eye calibration.")

TEACHING_PROGRESS = Channel("teaching_progress", m.TeachingProgress, 1, True, ("teaching",),
                             "Retained: the program being taught, its points and splines, the latest answer.")
PLAYBACK_PROGRESS = Channel("playback_progress", m.PlaybackProgress, 1, True, ("playback",),
                            "Retained: the loaded program, parameters, dry-run path and playing progress.")
PLAYBACK_PARAMETERS = Channel("playback_parameters", m.PlaybackParametersSet, 1, False, ("gui", "cli"),
                              "Playback parameters in SI units from the GUI or keyboard.", momentary=True)

CHANNELS: tuple[Channel, ...] = (
    STATUS, HEARTBEAT, ERROR, INTENT, FSM_STATE, FSM_RESULT, MODE_COMMAND, MODE_EVENT,
    FINGERTIP, MARKER, CAMERA, PREVIEW, HAND, CALIBRATION, UTTERANCE, TALK, TELEOP_STATUS,
    ROBOT_STATE, ROBOT_CONNECTION, ROBOT_COMMAND, ROBOT_RESULT, ESTOP, CAPTURE, ROBOT_CAMERA, SIM_STATUS,
    HANDEYE_START, HANDEYE_RESULT, TEACHING_PROGRESS, PLAYBACK_PROGRESS, PLAYBACK_PARAMETERS)

# Broker accounts: one per cell and service (the ACL lets each read only its cell and write only below
# nocode/v1/<cell>/<service>/). The broker makes the account the connection's client id, so an account is one
# connection and nobody can take another's session: tools (the `cli` role: keyboard, scripts, tests) get
# several accounts, one per connection.
SERVICES: tuple[str, ...] = ("fsm", "cli", "gui", "voice", "vision", "vision_teleop", "teaching", "teleop",
                             "playback", "robot_bridge", "sim_robot", "handeye")
TOOLS = "cli"
TOOL_ACCOUNTS = 8  # connections of the cli role at a time, per cell


def account(cell: str, service: str, number: int = 1) -> str:
    """The broker account of `service` in `cell`: cell1.fsm; a tool's further ones are cell1.cli.2, ..."""
    check_segment(cell, "cell")
    check_segment(service, "service")
    return f"{cell}.{service}" if number == 1 else f"{cell}.{service}.{number}"


def accounts(cell: str) -> list[tuple[str, str]]:
    """(account, service it publishes as) of every connection a cell has."""
    out = [(account(cell, s), s) for s in SERVICES]
    return out + [(account(cell, TOOLS, n), TOOLS) for n in range(2, TOOL_ACCOUNTS + 1)]
