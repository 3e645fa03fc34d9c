"""A broker restart loses nothing: services reconnect, republish their retained state, and QoS 1 intents
sent during the outage are delivered."""

import shutil
import socket

from shared import topics
from shared.broker import LocalBroker
from shared.bus import Bus
from shared.commands import Command, Mode
from shared.messages import CameraState, CameraStatus, FsmState, Intent, IntentSource, ServiceStatus
from testbed.harness import bus_settings


def keyboard(command: Command) -> Intent:
    return Intent(command=command, source=IntentSource.keyboard)


def test_intent_sent_while_the_broker_is_down_is_delivered(broker, start_service, client):
    # a command may wait this long here: the test is about delivery, tests/test_command_safety.py about age
    start_service("fsm", env={"NOCODE_BUS__COMMAND_MAX_AGE_S": "60"})
    rec = client(command_max_age_s=60).watch(topics.FSM_STATE, "fsm").start()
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


def test_retained_state_published_before_connecting_arrives_once(broker, client):
    """A service's first retained message (the camera's `starting`) sent before its bus connected arrived
    twice with one sequence number: once from the client's queue, once from the republish on connect."""
    watcher = client().watch(topics.CAMERA, "vision").start()
    bus = Bus(bus_settings(broker.files), "cell1", "vision", persistent=False)
    try:
        bus.publish(topics.CAMERA, CameraStatus(camera="c", state=CameraState.starting, detail="d", fps=30.0))
        bus.start(wait_s=10)
        bus.publish(topics.CAMERA, CameraStatus(camera="c", state=CameraState.streaming, detail="d", fps=30.0))
        # one publisher, one topic: in order, so a second `starting` would have come before this
        watcher.wait_for(CameraStatus, lambda m: m.state is CameraState.streaming)
        starting = [m for m in watcher.of(CameraStatus) if m.state is CameraState.starting]
        assert len(starting) == 1, [m.header.seq for m in starting]
    finally:
        bus.close(publish_offline=False)


def test_a_broker_on_free_ports_moves_to_others_when_one_is_taken_before_it_binds(tmp_path):
    """Two test runs on one machine: a port found free may be taken before Mosquitto binds it."""
    broker = LocalBroker.on_free_ports(tmp_path / "broker")
    chosen = broker.files.ports
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", chosen[0]))
        taken.listen()
        with broker:
            assert broker.files.ports != chosen and chosen[0] not in broker.files.ports
            assert "Address already in use" in broker.log_path.read_text()
            said = Bus(bus_settings(broker.files), "cell1", "cli", persistent=False)
            said.start(wait_s=10)
            said.close()
            moved = broker.files.ports
            broker.stop()
            broker.start()  # clients know these ports now: a restart keeps them
            assert broker.files.ports == moved
