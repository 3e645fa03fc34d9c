"""What the services really publish validates against docs/asyncapi.yaml, the document an integrator builds
against: every message seen on the bus during a session, checked with a JSON Schema validator."""

from __future__ import annotations

import json
import threading
import time

import jsonschema
import paho.mqtt.client as mqtt
import yaml
from paho.mqtt.enums import CallbackAPIVersion

from shared import topics
from shared.bus import claim_account
from shared.commands import Command, Mode
from shared.config import REPO_ROOT
from shared.messages import (
    ErrorReport,
    FingertipPose,
    FsmState,
    Intent,
    IntentResult,
    IntentSource,
    RobotOutcome,
    RobotState,
    SimulatorStatus,
    TrackingState,
)
from shared.robot_client import RobotClient
from testbed.harness import ServiceProcess, bus_settings
from testbed.vision import scenarios as S
from tests.robot_support import start_sim
from tests.vision_support import make


def validators() -> dict[str, jsonschema.protocols.Validator]:
    """Channel kind → a validator of its payload schema, references resolved inside the document."""
    doc = yaml.safe_load((REPO_ROOT / "docs" / "asyncapi.yaml").read_text())
    out = {}
    for kind, channel in doc["channels"].items():
        (message_ref,) = [m["$ref"] for m in channel["messages"].values()]
        message = doc["components"]["messages"][message_ref.rsplit("/", 1)[1]]
        schema = {"$ref": message["payload"]["$ref"], "components": {"schemas": doc["components"]["schemas"]}}
        out[kind] = jsonschema.Draft202012Validator(schema)
    return out


class Wire:
    """Every message published in a cell, as bytes, from the broker (a raw client with a tool account)."""

    def __init__(self, files):
        self.seen: list[tuple[str, bytes]] = []
        self._lock = threading.Lock()
        settings = bus_settings(files)
        account, self._claim = claim_account(settings, "cell1", topics.TOOLS)
        self._client = mqtt.Client(CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv5)
        self._client.username_pw_set(account, settings.password_for(account))
        self._client.on_message = self._keep
        self._client.on_connect = lambda c, u, f, rc, p: c.subscribe(f"{topics.ROOT}/cell1/#", qos=1)
        self._client.connect("127.0.0.1", files.port)
        self._client.loop_start()

    def _keep(self, client, userdata, msg) -> None:
        with self._lock:
            self.seen.append((msg.topic, msg.payload))

    def wait_seen(self, kinds: set[str], timeout_s: float = 20.0) -> None:
        """Until a message of every kind has come here too (this client gets them apart from the test's: a
        suite run had the test's client get the error report and this one not yet), or the time is up (the
        check then says which kind is missing)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                if kinds <= {topic.rsplit("/", 1)[1] for topic, _ in self.seen}:
                    return
            time.sleep(0.05)

    def close(self) -> None:
        self._client.loop_stop()
        self._client.disconnect()
        if self._claim is not None:
            self._claim.close()

    def check(self, skip=("intent",)) -> set[str]:
        """The kinds seen; fails listing the messages that do not validate (kinds in `skip` are the test's)."""
        check, kinds, problems = validators(), set(), []
        with self._lock:
            messages = list(self.seen)
        for topic, payload in messages:
            kind = topic.rsplit("/", 1)[1]
            if kind in skip:
                continue
            kinds.add(kind)
            problems += [f"{topic}: {e.message}" for e in check[kind].iter_errors(json.loads(payload))]
        assert not problems, "\n".join(problems[:20])
        return kinds


SESSION_KINDS = {"status", "heartbeat", "result", "state", "mode_command", "teaching_progress", "error"}
CELL_KINDS = {"robot_state", "robot_connection", "robot_command", "robot_result", "sim_status", "fingertip",
              "marker", "camera", "preview"}


def test_every_message_of_a_session_validates_against_the_asyncapi_document(start_service, client, broker,
                                                                              tmp_path):
    wire = Wire(broker.files)
    try:
        start_service("fsm", env={"NOCODE_HEARTBEAT_S": "0.2"})
        start_service("teaching", env={"NOCODE_DATABASE": str(tmp_path / "programs.db"), "NOCODE_HEARTBEAT_S": "0.2"})
        rec = client().watch(topics.FSM_RESULT, "fsm").watch(topics.FSM_STATE, "fsm") \
            .watch(topics.TEACHING_PROGRESS, "teaching").watch(topics.ERROR, "fsm").start()
        for command, slots in ((Command.help, {}), (Command.set_speed, {"value": 50}), (Command.teaching_mode, {}),
                               (Command.take_point, {}), (Command.delete, {}), (Command.home, {})):
            sent = rec.bus.publish(topics.INTENT, Intent(command=command, slots=slots, source=IntentSource.keyboard))
            rec.wait_for(IntentResult, lambda r, seq=sent.seq: r.intent.header.seq == seq)
        rec.wait_for(FsmState, lambda s: s.mode is Mode.idle and s.last_command is Command.home)
        intent_topic = topics.INTENT.topic("cell1", "cli")
        rec.bus.publish_raw(intent_topic, b'{"command": "home"}').wait_for_publish(5)  # no header
        # a NaN slot (Python's json writes it): once echoed in fsm/result as null, which broke the schema
        nan = {"header": {"schema_version": 1, "source": "cli", "seq": 1, "stamp": time.time()},
               "command": "set_speed", "slots": {"value": float("nan")}, "source": "keyboard"}
        rec.bus.publish_raw(intent_topic, json.dumps(nan).encode()).wait_for_publish(5)
        rec.wait_for(ErrorReport, lambda e: "finite" in e.reason)
        wire.wait_seen(SESSION_KINDS)
    finally:
        wire.close()
    kinds = wire.check()
    assert kinds >= SESSION_KINDS, kinds


def test_the_robot_and_the_camera_publish_what_the_document_says(start_service, client, broker, tmp_path):
    # generated here: the suite must not depend on `make recordings` having run
    recording = make(tmp_path / "camera.db3", S.calibration(10) + S.hold(S.target_grid()["T5"], 40, "T5"))
    wire = Wire(broker.files)
    sim, host = start_sim(broker.files)
    bridge = ServiceProcess("robot_bridge", broker.files, env={"NOCODE_UR__HOST": host}).start()
    try:
        bridge.wait_online()
        start_service("vision", env={"NOCODE_SOURCE__PATH": str(recording.path),
                                     "NOCODE_CALIBRATION__PROFILES_DIR": str(tmp_path / "profiles")})
        rec = client().watch(topics.FINGERTIP, "vision").watch(topics.ROBOT_STATE, "robot_bridge") \
            .watch(topics.SIM_STATUS, "sim_robot").start()
        rec.wait_for(RobotState, lambda s: s.connected and s.program_running, timeout_s=20)
        robot = RobotClient(rec.bus)
        pose = rec.wait_for(RobotState).tcp_pose
        moved = robot.send({"kind": "move_to", "pose": [*pose[:2], pose[2] - 0.01, *pose[3:]], "speed_mps": 0.1,
                            "acceleration_mps2": 1.0})
        assert moved.result(20).outcome is RobotOutcome.done
        rec.wait_for(FingertipPose, lambda f: f.tracking is TrackingState.tracked, timeout_s=30)
        rec.wait_for(SimulatorStatus, timeout_s=5)
        wire.wait_seen(CELL_KINDS)
    finally:
        bridge.stop()
        sim.stop()
        wire.close()
    kinds = wire.check()
    assert kinds >= CELL_KINDS, kinds
