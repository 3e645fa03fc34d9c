"""Malformed messages get an `error` answer with the reason, and the service keeps working."""

import json

import pytest

from shared import topics
from shared.commands import Command, Mode
from shared.messages import ErrorReport, FsmState, Heartbeat, Intent, IntentResult, IntentSource, Outcome

INTENT_TOPIC = "nocode/v1/cell1/cli/intent"


def valid() -> dict:
    return {"header": {"schema_version": 1, "source": "cli", "seq": 1, "stamp": 1.0},
            "command": "teaching_mode", "source": "keyboard"}


CASES = {
    "invalid json": (b'{"command": "home",', "Invalid JSON"),
    "not an object": (b"[1, 2, 3]", "invalid Intent"),
    "wrong schema version": (json.dumps({**valid(), "header": {**valid()["header"], "schema_version": 2}}).encode(),
                             "schema_version 2 is not supported"),
    "unknown command": (json.dumps({**valid(), "command": "fly"}).encode(), "command: Input should be"),
    "unknown field": (json.dumps({**valid(), "sudo": True}).encode(), "sudo: Extra inputs are not permitted"),
    "confidence out of range": (json.dumps({**valid(), "confidence": 3}).encode(), "confidence"),
    "oversized": (json.dumps({**valid(), "text": "x" * 400_000}).encode(), "exceeds the limit of 262144"),
    # numbers are what they claim: finite, not booleans, not strings (echoed back they would break the schema)
    "NaN slot": (json.dumps({**valid(), "command": "set_speed", "slots": {"value": float("nan")}}).encode(),
                 "finite number"),
    "Infinity slot": (json.dumps({**valid(), "command": "set_speed", "slots": {"value": float("inf")}}).encode(),
                      "finite number"),
    "1e999 slot": (json.dumps({**valid(), "command": "set_speed"})[:-1].encode() + b', "slots": {"value": 1e999}}',
                   "finite number"),
    "boolean slot": (json.dumps({**valid(), "command": "set_speed", "slots": {"value": True}}).encode(),
                     "valid number"),
    "boolean confidence": (json.dumps({**valid(), "confidence": True}).encode(), "confidence: Input should be"),
    "string schema version": (json.dumps({**valid(), "header": {**valid()["header"], "schema_version": "1"}}).encode(),
                              "schema_version: Input should be a valid integer"),
}


@pytest.mark.parametrize("case", CASES)
def test_bad_intent_gets_an_error_and_the_fsm_keeps_working(case, fsm, client):
    payload, reason = CASES[case]
    rec = client().watch(topics.ERROR, "fsm").watch(topics.FSM_RESULT, "fsm").watch(topics.FSM_STATE, "fsm").start()
    rec.bus.publish_raw(INTENT_TOPIC, payload, qos=1).wait_for_publish(5)
    error = rec.wait_for(ErrorReport)
    assert error.service == "fsm" and error.topic == INTENT_TOPIC
    assert reason in error.reason
    assert not rec.of(IntentResult), "a refused message must not reach the FSM's logic"

    sent = rec.bus.publish(topics.INTENT, Intent(command=Command.teaching_mode, source=IntentSource.keyboard))
    assert rec.wait_for(IntentResult, lambda r: r.intent.header.seq == sent.seq).outcome is Outcome.accepted
    rec.wait_for(FsmState, lambda s: s.mode is Mode.teaching)


def test_refusals_are_counted_in_the_heartbeat(start_service, client):
    start_service("fsm", env={"NOCODE_HEARTBEAT_S": "0.2"})
    rec = client().watch(topics.HEARTBEAT, "fsm").start()
    rec.bus.publish_raw(INTENT_TOPIC, b"nonsense").wait_for_publish(5)
    beat = rec.wait_for(Heartbeat, lambda h: h.errors >= 1)
    assert beat.service == "fsm" and beat.uptime_s > 0
