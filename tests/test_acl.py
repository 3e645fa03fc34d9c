"""The broker's accounts and ACL (generated from shared/topics.py): each service writes only below its own
name, and only the kinds of message it publishes."""

import socket
import ssl
import subprocess
import threading
import time

import paho.mqtt.client as mqtt
import pytest
from paho.mqtt.enums import CallbackAPIVersion

from shared import topics
from shared.broker import ensure_tls
from shared.bus import Bus
from shared.commands import Command
from shared.messages import Availability, Intent, IntentResult, IntentSource, Outcome, ServiceStatus
from testbed.harness import ServiceProcess, bus_settings

NOT_AUTHORIZED = 135
NO_MATCHING_SUBSCRIBERS = 16  # a success code: accepted, nobody listening


def connect(files, username, password):
    """A raw MQTT 5 client; returns (client, connack reason code)."""
    done = threading.Event()
    codes = []
    client = mqtt.Client(CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv5)
    if username is not None:
        client.username_pw_set(username, password)

    def on_connect(c, userdata, flags, reason_code, props):
        codes.append(reason_code)
        done.set()

    client.on_connect = on_connect
    client.connect("127.0.0.1", files.port)
    client.loop_start()
    assert done.wait(5), "no CONNACK"
    return client, codes[0]


def password(files, account):
    return (files.secrets_dir / f"{account}.password").read_text().strip()


def puback_code(client, topic) -> int:
    acked = threading.Event()
    codes = {}

    def on_publish(c, userdata, mid, reason_code, props):
        codes[mid] = reason_code.value
        acked.set()

    client.on_publish = on_publish
    info = client.publish(topic, b"{}", qos=1)
    assert acked.wait(5), "no PUBACK"
    return codes[info.mid]


WRITES = {
    "cell1.cli": [("nocode/v1/cell1/cli/intent", NO_MATCHING_SUBSCRIBERS),
                  ("nocode/v1/cell1/fsm/state", NOT_AUTHORIZED),  # another's name
                  ("nocode/v1/cell2/cli/intent", NOT_AUTHORIZED),  # its own name in another cell
                  ("nocode/v1/cell2/robot_bridge/command", NOT_AUTHORIZED),
                  ("elsewhere/topic", NOT_AUTHORIZED)],
    "cell1.cli.5": [("nocode/v1/cell1/cli/intent", NO_MATCHING_SUBSCRIBERS),  # a tool's further account
                    ("nocode/v1/cell1/cli.5/intent", NOT_AUTHORIZED)],
    "cell2.fsm": [("nocode/v1/cell2/fsm/state", NO_MATCHING_SUBSCRIBERS),
                  ("nocode/v1/cell1/fsm/state", NOT_AUTHORIZED)],
    "cell1.vision": [("nocode/v1/cell1/vision/fingertip", NO_MATCHING_SUBSCRIBERS),
               ("nocode/v1/cell1/vision/estop", NO_MATCHING_SUBSCRIBERS),  # anyone may stop the robot
               ("nocode/v1/cell1/vision/intent", NOT_AUTHORIZED),  # its own name, but not an input
               ("nocode/v1/cell1/vision/robot_command", NOT_AUTHORIZED),
               ("nocode/v1/cell1/vision/state", NOT_AUTHORIZED)],
}


@pytest.mark.parametrize("account", WRITES)
def test_an_account_writes_only_the_kinds_it_publishes_below_its_own_name(broker, account):
    files = broker.files
    client, rc = connect(files, account, password(files, account))
    assert not rc.is_failure
    try:
        assert [(topic, puback_code(client, topic)) for topic, _ in WRITES[account]] == WRITES[account]
    finally:
        client.loop_stop()
        client.disconnect()


@pytest.mark.parametrize("username,secret", [("intruder", "guess"), ("cell1.fsm", "wrong password"), (None, None)],
                         ids=["unknown user", "wrong password", "anonymous"])
def test_unknown_or_anonymous_clients_are_refused(broker, username, secret):
    client, rc = connect(broker.files, username, secret)
    client.loop_stop()
    assert rc.is_failure
    assert rc.value in (NOT_AUTHORIZED, 134)  # 134: bad user name or password


def test_passwords_are_generated_per_account_and_not_in_the_repo(broker):
    files = broker.files
    cli, fsm, other_fsm = password(files, "cell1.cli"), password(files, "cell1.fsm"), password(files, "cell2.fsm")
    assert len(cli) >= 24 and len({cli, fsm, other_fsm}) == 3
    passwd = (files.root / "local" / "passwd").read_text()
    assert "cell1.cli:$7$" in passwd and cli not in passwd, "the broker's file holds hashes only"


def this_machines_other_addresses() -> list[str]:
    """The addresses of this machine's interfaces other than loopback (IPv4 and IPv6)."""
    out = subprocess.run(["hostname", "-I"], capture_output=True, text=True, check=False).stdout.split()
    return [a for a in out if a not in ("127.0.0.1", "::1")] + ["::1"]


def test_both_listeners_answer_on_loopback_only(broker):
    """The WebSocket listener was seen on every interface (Mosquitto 2.0.11): it now binds its address."""
    others = this_machines_other_addresses()
    for port in (broker.files.port, broker.files.ws_port):
        socket.create_connection(("127.0.0.1", port), timeout=2).close()
        for address in others:
            with pytest.raises(OSError):
                socket.create_connection((address, port), timeout=2).close()


def test_a_service_talks_over_tls_verified_by_the_installations_authority(broker, start_service, client):
    start_service("fsm", env={"NOCODE_BUS__TLS": "true"})  # the FSM reaches the broker on its TLS port only
    keyboard = client(tls=True).watch(topics.FSM_RESULT, "fsm").start()
    sent = keyboard.bus.publish(topics.INTENT, Intent(command=Command.help, source=IntentSource.keyboard))
    assert keyboard.wait_for(IntentResult, lambda r: r.intent.header.seq == sent.seq).outcome is Outcome.help


def test_the_tls_listener_refuses_plain_mqtt_and_a_broker_certificate_from_another_authority(broker, tmp_path):
    files = broker.files
    plain = mqtt.Client(CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv5)
    plain.username_pw_set("cell1.cli", password(files, "cell1.cli"))
    acks = []
    plain.on_connect = lambda *args: acks.append(args)
    plain.connect("127.0.0.1", files.tls_port)
    codes = [plain.loop(timeout=1) for _ in range(3)]  # the broker wants a TLS handshake: it drops the line
    assert mqtt.MQTT_ERR_CONN_LOST in codes and not acks, codes
    ensure_tls(tmp_path / "other", ("127.0.0.1",))
    impostor_check = mqtt.Client(CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv5)
    impostor_check.tls_set(ca_certs=str(tmp_path / "other" / "ca.crt"))
    with pytest.raises(ssl.SSLCertVerificationError):
        impostor_check.connect("127.0.0.1", files.tls_port)


def test_a_connection_cannot_take_over_another_accounts_client_id(broker, start_service, client):
    """The broker makes the account the client id: the voice account asking for the FSM's id gets its own."""
    fsm = start_service("fsm")
    keyboard = client().watch(topics.FSM_RESULT, "fsm").watch(topics.STATUS, "fsm").start()
    files = broker.files
    impostors = []
    for client_id in ("cell1.fsm", "nocode-cell1-fsm", "fsm"):  # the FSM's id, and what it used to be
        impostor = mqtt.Client(CallbackAPIVersion.VERSION2, client_id=client_id, protocol=mqtt.MQTTv5)
        impostor.username_pw_set("cell1.voice", password(files, "cell1.voice"))
        impostor.connect("127.0.0.1", files.port)
        impostor.loop_start()
        impostors.append(impostor)
    try:
        time.sleep(1.0)  # what a takeover needs: the broker closes the old connection at CONNECT
        sent = keyboard.bus.publish(topics.INTENT, Intent(command=Command.help, source=IntentSource.keyboard))
        assert keyboard.wait_for(IntentResult, lambda r: r.intent.header.seq == sent.seq).outcome is Outcome.help
        assert all(s.availability is Availability.online for s in keyboard.of(ServiceStatus)), "the FSM was kicked"
        assert fsm.process.poll() is None and "took" not in fsm.output()
    finally:
        for impostor in impostors:
            impostor.loop_stop()
            impostor.disconnect()


def test_a_service_started_twice_on_one_machine_refuses_to_start(broker, start_service):
    first = start_service("teaching", env={"NOCODE_DATABASE": str(broker.files.root / "a.db")})
    second = ServiceProcess("teaching", broker.files, env={"NOCODE_DATABASE": str(broker.files.root / "b.db")})
    assert second.start().process.wait(30) == 2
    assert "account cell1.teaching is in use by another process on this machine" in second.output()
    assert "running twice" in second.output()
    time.sleep(1.0)
    assert first.process.poll() is None and "lost the broker" not in first.output()


def test_a_second_connection_with_a_services_account_gives_up_instead_of_taking_turns(broker, start_service):
    """A connection from elsewhere (no lock file in common) with the account: the broker lets the newer one
    in, and the two would knock each other off at every reconnect for ever. The one that joined gives up."""
    teaching = start_service("teaching", env={"NOCODE_DATABASE": str(broker.files.root / "a.db"),
                                              "NOCODE_BUS__RECONNECT_MAX_S": "1"})
    time.sleep(3.5)  # connected longer than its reconnect delays (1 s) plus 2 s: an established connection
    elsewhere = Bus(bus_settings(broker.files), "cell1", "teaching", account="cell1.teaching")
    elsewhere.start(wait_s=10)
    try:
        assert elsewhere.taken_over.wait(60), teaching.output()
        time.sleep(2.0)
        assert teaching.process.poll() is None and "takes this one off" not in teaching.output()
        assert teaching.output().count("lost the broker") <= 3
    finally:
        elsewhere.close(publish_offline=False)
