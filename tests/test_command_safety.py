"""A command reaches the cell only when a person gave it, now, from an account allowed to give it: retained,
stale, queued-while-down and foreign commands are refused with the reason on the receiver's error topic; the
FSM's state keeps its order across restarts; the modes go safe when the FSM dies."""

from __future__ import annotations

import json
import time

import pytest
from conftest import Recorder

from shared import topics
from shared.broker import LocalBroker
from shared.bus import Bus
from shared.commands import Command, Mode
from shared.messages import (
    ErrorReport,
    FsmState,
    Intent,
    IntentResult,
    IntentSource,
    Outcome,
    TeachingProgress,
)
from testbed.harness import ServiceProcess, bus_settings


def intent_payload(source: str = "voice", stamp: float | None = None, command: str = "teaching_mode",
                   intent_source: str = "voice") -> bytes:
    return json.dumps({"header": {"schema_version": 1, "source": source, "seq": 1,
                                  "stamp": time.time() if stamp is None else stamp},
                       "command": command, "source": intent_source}).encode()


def keyboard(command: Command) -> Intent:
    return Intent(command=command, source=IntentSource.keyboard)


def test_a_retained_intent_is_never_obeyed_however_it_is_stamped(start_service, client):
    voice = client(account="voice").start()
    topic = topics.INTENT.topic("cell1", "voice")
    voice.bus.publish_raw(topic, intent_payload(stamp=0.0), retain=True).wait_for_publish(5)
    rec = client().watch(topics.ERROR, "fsm").watch(topics.FSM_STATE, "fsm").watch(topics.FSM_RESULT, "fsm").start()
    fsm = start_service("fsm")
    assert "retained" in rec.wait_for(ErrorReport, lambda e: e.topic == topic).reason
    # a fresh stamp makes no difference, with the FSM up (the flag arrives as published) or restarted
    voice.bus.publish_raw(topic, intent_payload(), retain=True).wait_for_publish(5)
    rec.wait_for(ErrorReport, lambda e: e.topic == topic and "retained" in e.reason
                 and '"stamp": 0.0' not in e.payload_excerpt)
    fsm.stop()
    rec.clear()
    start_service("fsm")
    assert "retained" in rec.wait_for(ErrorReport, lambda e: e.topic == topic).reason
    sent = rec.bus.publish(topics.INTENT, keyboard(Command.playback_mode))
    assert rec.wait_for(IntentResult, lambda r: r.intent.header.seq == sent.seq).outcome is Outcome.accepted
    assert not [r for r in rec.of(IntentResult) if r.intent.command is Command.teaching_mode]
    assert all(s.mode is not Mode.teaching for s in rec.of(FsmState))


def test_an_intent_queued_for_a_dead_fsm_is_not_obeyed_when_it_comes_back(start_service, client):
    fsm = start_service("fsm")  # a persistent session: the broker queues its QoS 1 messages while it is down
    rec = client().watch(topics.FSM_STATE, "fsm").watch(topics.FSM_RESULT, "fsm").watch(topics.ERROR, "fsm").start()
    rec.wait_for(FsmState, lambda s: s.mode is Mode.idle)
    fsm.process.kill()
    fsm.process.wait()
    queued = rec.bus.publish(topics.INTENT, keyboard(Command.teaching_mode))
    assert queued.wait(5)
    time.sleep(3.0)  # past the message's expiry (bus.command_max_age_s, 2 s): nobody is asking any more
    rec.clear()
    start_service("fsm")
    sent = rec.bus.publish(topics.INTENT, keyboard(Command.playback_mode))
    assert rec.wait_for(IntentResult, lambda r: r.intent.header.seq == sent.seq).outcome is Outcome.accepted
    assert not [r for r in rec.of(IntentResult) if r.intent.header.seq == queued.seq]
    assert all(s.mode is not Mode.teaching for s in rec.of(FsmState))


def test_a_command_stamped_long_ago_or_ahead_is_refused_with_the_reason(fsm, client):
    rec = client().watch(topics.ERROR, "fsm").watch(topics.FSM_RESULT, "fsm").start()
    topic = topics.INTENT.topic("cell1", "cli")
    rec.bus.publish_raw(topic, intent_payload("cli", time.time() - 10, intent_source="keyboard")).wait_for_publish(5)
    error = rec.wait_for(ErrorReport, lambda e: e.topic == topic)
    assert "stale 'intent'" in error.reason and "command_max_age_s" in error.reason
    rec.clear()
    rec.bus.publish_raw(topic, intent_payload("cli", time.time() + 60, intent_source="keyboard")).wait_for_publish(5)
    assert "in the future" in rec.wait_for(ErrorReport, lambda e: e.topic == topic).reason
    assert not rec.of(IntentResult)


@pytest.fixture
def loose_broker(tmp_path):
    """An integrator's broker whose ACL only keeps accounts below their own names (as ours did): the
    receivers must still refuse what the channel does not allow."""
    loose = "".join(f"user {name}\ntopic read nocode/v1/#\ntopic write nocode/v1/+/{service}/#\n"
                    for name, service in topics.accounts("cell1"))
    with LocalBroker.on_free_ports(tmp_path / "loose", loose) as b:
        yield b


def test_an_intent_from_an_account_that_is_no_input_or_under_another_name_is_refused(loose_broker):
    fsm = ServiceProcess("fsm", loose_broker.files).start()
    buses = [Bus(bus_settings(loose_broker.files), "cell1", account, persistent=False)
             for account in ("cli", "vision", "voice")]
    try:
        fsm.wait_online()
        rec, vision, voice = Recorder(buses[0]), buses[1], buses[2]
        rec.watch(topics.ERROR, "fsm").watch(topics.FSM_RESULT, "fsm").start()
        vision.start(wait_s=10)
        voice.start(wait_s=10)
        vision_topic = "nocode/v1/cell1/vision/intent"  # this broker lets vision write below its own name
        vision.publish_raw(vision_topic, intent_payload("vision")).wait_for_publish(5)
        reason = rec.wait_for(ErrorReport, lambda e: e.topic == vision_topic).reason
        assert "'vision' may not publish 'intent'" in reason and "voice" in reason
        voice_topic = topics.INTENT.topic("cell1", "voice")
        voice.publish_raw(voice_topic, intent_payload("gui", intent_source="gui")).wait_for_publish(5)
        reason = rec.wait_for(ErrorReport, lambda e: e.topic == voice_topic).reason
        assert "is not the publishing account 'voice'" in reason
        assert not rec.of(IntentResult)
    finally:
        for bus in buses:
            bus.close(publish_offline=False)
        fsm.stop()


def test_the_fsm_state_keeps_its_order_across_a_restart(start_service, client):
    fsm = start_service("fsm")
    rec = client().watch(topics.FSM_STATE, "fsm").start()
    sent = rec.bus.publish(topics.INTENT, keyboard(Command.teaching_mode))
    before = rec.wait_for(FsmState, lambda s: s.mode is Mode.teaching)
    assert sent.wait(5)
    fsm.process.kill()
    fsm.process.wait()
    rec.clear()
    start_service("fsm")
    after = rec.wait_for(FsmState, lambda s: s.mode is Mode.idle)
    assert after.header.seq > before.header.seq  # a subscriber ordering by sequence number is not fooled
    time.sleep(0.5)
    seqs = [s.header.seq for s in rec.of(FsmState)]
    assert len(seqs) == len(set(seqs)), seqs


def test_a_retained_state_older_than_one_seen_is_ignored(start_service, client):
    """What a restarted broker does when it serves a state from its last autosave."""
    fsm = start_service("fsm")
    rec = client().watch(topics.FSM_STATE, "fsm").start()
    current = rec.wait_for(FsmState)
    fsm.stop()  # its account is one connection: the impostor below would take the FSM off the broker
    impostor = client(account="fsm").start()  # the FSM's account, as the broker's own store would speak for it
    topic = topics.FSM_STATE.topic("cell1", "fsm")
    old = current.model_copy(update={"mode": Mode.teaching, "sub_state": "teaching"})
    old_header = current.header.model_copy(update={"stamp": current.header.stamp - 10})
    impostor.bus.publish_raw(topic, old.model_copy(update={"header": old_header}).model_dump_json().encode(),
                             retain=True).wait_for_publish(5)
    newer_header = current.header.model_copy(update={"stamp": time.time(), "seq": current.header.seq + 1})
    impostor.bus.publish_raw(topic, current.model_copy(update={"header": newer_header}).model_dump_json().encode(),
                             retain=True).wait_for_publish(5)
    rec.wait_for(FsmState, lambda s: s.header.seq == newer_header.seq)
    assert all(s.mode is Mode.idle for s in rec.of(FsmState))


def test_a_mode_service_leaves_its_mode_when_the_fsm_dies(start_service, client, tmp_path):
    fsm = start_service("fsm")
    start_service("teaching", env={"NOCODE_DATABASE": str(tmp_path / "programs.db")})
    rec = client().watch(topics.TEACHING_PROGRESS, "teaching").start()
    rec.bus.publish(topics.INTENT, keyboard(Command.teaching_mode))
    rec.wait_for(TeachingProgress, lambda p: p.sub_state == "ready")
    rec.clear()
    fsm.process.kill()
    rec.wait_for(TeachingProgress, lambda p: p.sub_state == "idle", timeout_s=60)  # the broker's keepalive
