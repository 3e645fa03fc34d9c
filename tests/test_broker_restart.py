"""A broker restart loses nothing: services reconnect, republish their retained state, and QoS 1 intents
sent during the outage are delivered."""

import shutil

from shared import topics
from shared.commands import Command, Mode
from shared.messages import FsmState, Intent, IntentSource, ServiceStatus


def keyboard(command: Command) -> Intent:
    return Intent(command=command, source=IntentSource.keyboard)


def test_intent_sent_while_the_broker_is_down_is_delivered(broker, fsm, client):
    rec = client().watch(topics.FSM_STATE, "fsm").start()
    rec.bus.publish(topics.INTENT, keyboard(Command.teaching_mode))
    rec.wait_for(FsmState, lambda s: s.mode is Mode.teaching)

    broker.stop()
    sent = rec.bus.publish(topics.INTENT, keyboard(Command.begin))  # queued by the client
    assert not sent.wait(0.5)
    broker.start()

    rec.wait_for(FsmState, lambda s: s.sub_state == "recording", timeout_s=20)
    assert sent.wait(5)


def test_service_republishes_retained_state_to_a_broker_that_lost_everything(broker, fsm, client):
    rec = client().watch(topics.FSM_STATE, "fsm").start()
    rec.bus.publish(topics.INTENT, keyboard(Command.playback_mode))
    rec.wait_for(FsmState, lambda s: s.mode is Mode.playback)
    rec.bus.close(publish_offline=False)

    broker.stop()
    shutil.rmtree(broker.files.root / "local" / "data")  # a new broker: no retained messages, no sessions
    (broker.files.root / "local" / "data").mkdir()
    broker.start()

    late = client().watch(topics.FSM_STATE, "fsm").watch(topics.STATUS, "fsm").start()
    assert late.wait_for(FsmState, timeout_s=20).mode is Mode.playback
    assert late.wait_for(ServiceStatus).availability == "online"
    assert fsm.process.poll() is None, "the service rode out the outage"
