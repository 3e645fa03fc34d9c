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
from shared.commands import Command, Mode
from shared.config import REPO_ROOT
from shared.messages import ErrorReport, FsmState, Intent, IntentResult, IntentSource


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


def test_every_message_of_a_session_validates_against_the_asyncapi_document(start_service, client, broker,
                                                                              tmp_path):
    seen: list[tuple[str, bytes]] = []
    lock = threading.Lock()
    raw = mqtt.Client(CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv5)
    raw.username_pw_set("cli", (broker.files.secrets_dir / "cli.password").read_text().strip())
    raw.on_message = lambda c, u, msg: (lock.acquire(), seen.append((msg.topic, msg.payload)), lock.release())
    raw.on_connect = lambda c, u, f, rc, p: c.subscribe(f"{topics.ROOT}/cell1/#", qos=1)
    raw.connect("127.0.0.1", broker.files.port)
    raw.loop_start()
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
    finally:
        raw.loop_stop()
        raw.disconnect()

    check = validators()
    kinds = set()
    problems = []
    with lock:
        messages = list(seen)
    for topic, payload in messages:
        kind = topic.rsplit("/", 1)[1]
        if kind == "intent":
            continue  # the malformed intents this test sent itself
        instance = json.loads(payload)
        kinds.add(kind)
        problems += [f"{topic}: {e.message}" for e in check[kind].iter_errors(instance)]
    assert not problems, "\n".join(problems[:20])
    assert {"status", "heartbeat", "result", "state", "mode_command", "teaching_progress", "error"} <= kinds, kinds
