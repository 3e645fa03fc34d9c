"""The MQTT bus every service talks through (paho-mqtt 2, MQTT 5).

What it does for a service:
- connects in the background and reconnects with backoff (paho's own), so a broker that is down at start
  or restarts later is waited for, with a clear log line, instead of crashing the service;
- keeps a persistent session (session expiry) so QoS 1 messages survive a reconnect; the client id is the
  account (cell1.fsm), which the broker enforces (use_username_as_clientid), so one account is one
  connection: a lock file keeps a second process on this machine from using it (a tool of the cli role
  takes a free one of its cell's tool accounts), and a connection that another one with its account keeps
  taking off the broker (from another machine) stops reconnecting instead of taking turns for ever;
- sets a retained `offline` last will on the service's status topic and publishes `online` on connect;
- stamps every outgoing message's header (source, sequence number, time); sequence numbers start at the
  start time in microseconds, so they keep increasing across restarts;
- sends commands (momentary channels) unretained with an MQTT 5 message expiry, so a command queued for a
  service that is down is dropped by the broker instead of executed minutes later;
- remembers what it published retained and publishes it again after a reconnect, so a broker that lost
  its state (restart without persistence) gets it back;
- validates every incoming payload against the channel's model, strictly (finite numbers, no booleans or
  strings for numbers); checks that the topic's publisher (the service of the broker-authenticated
  account: the ACL lets <cell>.<service> write only below the service's name) is one the channel allows
  and is the header's source; refuses a command that is retained or stamped longer ago than
  `command_max_age_s`. A refused message is answered on the service's own `error` topic and never reaches
  the handler;
- passes on a retained state (but a service's status, whose last will is stamped at connect) only if it is
  not older than the newest seen on its topic: a restarted broker may serve a state from its last autosave.
"""

from __future__ import annotations

import fcntl
import logging
import math
import os
import socket
import tempfile
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import paho.mqtt.client as mqtt
from paho.mqtt.enums import CallbackAPIVersion
from paho.mqtt.packettypes import PacketTypes
from paho.mqtt.properties import Properties
from paho.mqtt.subscribeoptions import SubscribeOptions
from pydantic import ValidationError

from shared import topics
from shared.config import BusSettings, ConfigError
from shared.messages import Availability, ErrorReport, Header, Message, ServiceStatus

log = logging.getLogger(__name__)

Handler = Callable[[Message, str], None]


class BusError(RuntimeError):
    pass


@dataclass(frozen=True)
class Sent:
    """A message handed to paho: its header sequence number, and its delivery to wait for."""

    seq: int
    mid: int
    bus: Bus

    def wait(self, timeout_s: float) -> bool:
        """True once the broker acknowledged it (QoS 1) or it was written (QoS 0); False on timeout or refusal.

        A message published while disconnected stays queued in paho and is sent on reconnect.
        """
        return self.bus._wait_delivered(self.mid, timeout_s)


@dataclass
class _Subscription:
    pattern: str
    channel: topics.Channel
    handler: Handler


def _describe_validation(exc: ValidationError) -> str:
    parts = []
    for e in exc.errors()[:5]:
        loc = ".".join(str(p) for p in e["loc"]) or "payload"
        parts.append(f"{loc}: {e['msg']}")
    return "; ".join(parts)


_SESSION_TAKEN_OVER = 142  # MQTT 5 DISCONNECT reason (Mosquitto 2.0.11 just closes the socket)
# Two connections with one account take turns: each is dropped when the other reconnects, so each lasts at
# most a reconnect delay. That many such short connections in a row, and this one gives up.
_QUICK_DROPS = 3


def claim_account(settings: BusSettings, cell: str, service: str):
    """The account a connection of `service` in `cell` logs in with, held by a lock file (flock, released
    when the holder closes or dies) so that no other process on this machine uses it: two connections with
    one account knock each other off the broker. Tools (the cli role) take a free one of several accounts.
    Returns (account, the held lock file)."""
    folder = Path(tempfile.gettempdir()) / f"nocode-accounts-{os.getuid()}"
    folder.mkdir(mode=0o700, exist_ok=True)
    several = service == topics.TOOLS and settings.password is None
    for number in range(1, (topics.TOOL_ACCOUNTS if several else 1) + 1):
        name = topics.account(cell, service, number)
        if number > 1 and not (settings.secrets_dir / f"{name}.password").is_file():
            break  # an installation with fewer tool accounts
        lock = open(folder / f"{settings.host}-{settings.port}-{name}.lock", "w")
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()
            continue
        return name, lock
    if several:
        raise BusError(f"every tool account of cell {cell} ({topics.account(cell, service)} ...) is in use by "
                       "another tool on this machine: close one")
    raise BusError(f"account {topics.account(cell, service)} is in use by another process on this machine: is "
                   f"{service} running twice? (one connection per account)")


class Bus:
    def __init__(self, settings: BusSettings, cell: str, service: str, *, account: str | None = None,
                 persistent: bool = True):
        self.settings = settings
        self.cell = topics.check_segment(cell, "cell")
        self.service = topics.check_segment(service, "service")
        self._claim = None
        if account is None:
            account, self._claim = claim_account(settings, cell, service)
        self.account = account
        self.taken_over = threading.Event()  # another connection logged in with this account
        self._connected_at = 0.0
        self._quick_drops = 0
        self.handled = 0
        self.errors = 0
        self._seq = time.time_ns() // 1000  # µs at start: later than any number the last run used
        self._newest: dict[str, tuple[float, int]] = {}  # retained topic → (stamp, seq) last passed on
        self._lock = threading.Lock()
        self._subscriptions: list[_Subscription] = []
        self._retained: dict[str, tuple[bytes, int]] = {}
        self._queued_retained: set[str] = set()  # published while disconnected: paho sends them on connect
        self._connected = threading.Event()
        self._delivery = threading.Condition()
        self._delivered: OrderedDict[int, int] = OrderedDict()  # mid → PUBACK reason code (bounded)
        self._persistent = persistent
        self._status_topic = topics.STATUS.topic(cell, service)

        # the broker replaces any client id by the account; asking for it keeps logs and tools consistent
        self._client = mqtt.Client(CallbackAPIVersion.VERSION2, client_id=self.account, protocol=mqtt.MQTTv5)
        self._client.username_pw_set(self.account, settings.password_for(self.account))
        self._port = settings.tls_port if settings.tls else settings.port
        if settings.tls:
            if not settings.ca_file.is_file():
                raise ConfigError(f"bus.ca_file: {settings.ca_file} not found (make broker-setup writes it)")
            self._client.tls_set(ca_certs=str(settings.ca_file))
        self._client.reconnect_delay_set(settings.reconnect_min_s, settings.reconnect_max_s)
        self._client.will_set(self._status_topic, self._encode(ServiceStatus(
            service=service, availability=Availability.offline, detail="connection lost")), qos=1, retain=True)
        self._client.on_connect = self._on_connect
        self._client.on_disconnect = self._on_disconnect
        self._client.on_connect_fail = self._on_connect_fail
        self._client.on_socket_open = self._on_socket_open
        self._client.on_message = self._on_message
        self._client.on_publish = self._on_publish

    # ---- lifecycle -----------------------------------------------------------------------------------

    def start(self, wait_s: float | None = None) -> None:
        """Connect in the background; with wait_s, fail if the broker has not accepted us by then."""
        props = Properties(PacketTypes.CONNECT)
        props.SessionExpiryInterval = self.settings.session_expiry_s if self._persistent else 0
        self._client.connect_async(self.settings.host, self._port, self.settings.keepalive_s,
                                   clean_start=not self._persistent, properties=props)
        self._client.loop_start()
        if wait_s is not None and not self.wait_connected(wait_s):
            self.close(publish_offline=False)
            raise BusError(f"{self.service}: broker at {self.settings.host}:{self._port} did not accept "
                           f"account {self.account!r} within {wait_s:.0f} s")

    def wait_connected(self, timeout_s: float) -> bool:
        return self._connected.wait(timeout_s)

    @property
    def connected(self) -> bool:
        return self._connected.is_set()

    def close(self, publish_offline: bool = True, detail: str = "stopped") -> None:
        if publish_offline and self.connected:
            self.publish_message(self._status_topic, ServiceStatus(
                service=self.service, availability=Availability.offline, detail=detail), qos=1, retain=True).wait(2.0)
        self._client.disconnect()
        self._client.loop_stop()
        if self._claim is not None:
            self._claim.close()  # the account is free for the next connection
            self._claim = None

    # ---- publishing ----------------------------------------------------------------------------------

    def _stamp(self, msg: Message) -> tuple[bytes, int]:
        with self._lock:
            self._seq += 1
            seq = self._seq
        stamped = msg.model_copy(update={"header": Header(source=self.service, seq=seq, stamp=time.time())})
        return stamped.model_dump_json().encode(), seq

    def _encode(self, msg: Message) -> bytes:
        return self._stamp(msg)[0]

    def publish(self, channel: topics.Channel, msg: Message) -> Sent:
        """Publish on this service's own topic of `channel`, with the channel's QoS and retain flag."""
        if not isinstance(msg, channel.model):
            raise TypeError(f"{channel.kind} carries {channel.model.__name__}, not {type(msg).__name__}")
        expiry = math.ceil(self.settings.command_max_age_s) if channel.momentary else None
        return self.publish_message(channel.topic(self.cell, self.service), msg, channel.qos, channel.retain,
                                    expiry)

    def publish_message(self, topic: str, msg: Message, qos: int, retain: bool, expiry_s: int | None = None) -> Sent:
        payload, seq = self._stamp(msg)
        return Sent(seq, self.publish_raw(topic, payload, qos, retain, expiry_s).mid, self)

    def publish_raw(self, topic: str, payload: bytes, qos: int = 1, retain: bool = False,
                    expiry_s: int | None = None) -> mqtt.MQTTMessageInfo:
        """Send bytes as they are (tools and tests); QoS 1 messages are queued while disconnected. With
        expiry_s, the broker drops the message if it cannot deliver it within that many seconds."""
        properties = None
        if expiry_s is not None:
            properties = Properties(PacketTypes.PUBLISH)
            properties.MessageExpiryInterval = expiry_s
        if retain:
            self._retained[topic] = (payload, qos)
            if qos > 0 and not self._connected.is_set():
                self._queued_retained.add(topic)
            else:
                self._queued_retained.discard(topic)
        info = self._client.publish(topic, payload, qos=qos, retain=retain, properties=properties)
        if info.rc not in (mqtt.MQTT_ERR_SUCCESS, mqtt.MQTT_ERR_NO_CONN):
            log.warning("%s: publish to %s failed: %s", self.service, topic, mqtt.error_string(info.rc))
        return info

    def _on_publish(self, client, userdata, mid, reason_code, properties) -> None:
        if reason_code.is_failure:
            log.warning("%s: the broker refused message %d: %s", self.service, mid, reason_code)
        with self._delivery:
            self._delivered[mid] = reason_code.value
            while len(self._delivered) > 4096:
                self._delivered.popitem(last=False)
            self._delivery.notify_all()

    def _wait_delivered(self, mid: int, timeout_s: float) -> bool:
        with self._delivery:
            if not self._delivery.wait_for(lambda: mid in self._delivered, timeout_s):
                return False
            return self._delivered.pop(mid) < 128

    # ---- subscribing ---------------------------------------------------------------------------------

    def subscribe(self, channel: topics.Channel, handler: Handler, publisher: str = topics.ANY) -> str:
        """Call handler(message, topic) for every valid message of `channel` in this cell from `publisher`."""
        pattern = channel.pattern(self.cell, publisher)
        self._subscriptions.append(_Subscription(pattern, channel, handler))
        if self.connected:
            self._client.subscribe(pattern, options=self._options(channel))
        return pattern

    @staticmethod
    def _options(channel: topics.Channel) -> SubscribeOptions:
        # a command's retain flag as its publisher set it, also when it comes live: a retained one is refused
        return SubscribeOptions(qos=channel.qos, retainAsPublished=channel.momentary)

    def _on_message(self, client, userdata, msg: mqtt.MQTTMessage) -> None:
        for sub in self._subscriptions:
            if mqtt.topic_matches_sub(sub.pattern, msg.topic):
                self._deliver(sub, msg)

    def _deliver(self, sub: _Subscription, msg: mqtt.MQTTMessage) -> None:
        size = len(msg.payload)
        if size > self.settings.max_payload_bytes:
            self._refuse(msg, f"payload of {size} bytes exceeds the limit of {self.settings.max_payload_bytes}")
            return
        try:
            parsed = sub.channel.model.model_validate_json(msg.payload, strict=True)
        except ValidationError as exc:
            self._refuse(msg, f"invalid {sub.channel.model.__name__}: {_describe_validation(exc)}")
            return
        reason = self._unauthorised(sub.channel, msg.topic, parsed) or self._stale(sub.channel, msg, parsed)
        if reason is not None:
            self._refuse(msg, reason)
            return
        # a status is exempt: its `offline` is the last will, stamped when the service connected
        if sub.channel.retain and sub.channel is not topics.STATUS and not self._is_newest(msg.topic, parsed):
            log.info("%s: ignored a state on %s older than one already seen", self.service, msg.topic)
            return
        try:
            sub.handler(parsed, msg.topic)
            self.handled += 1
        except Exception as exc:  # a handler bug must not take the service down
            log.exception("%s: handler for %s failed", self.service, msg.topic)
            self._refuse(msg, f"handler failed: {type(exc).__name__}: {exc}")

    @staticmethod
    def _unauthorised(channel: topics.Channel, topic: str, parsed: Message) -> str | None:
        """Why the publisher may not say this: the topic's service segment is the service of the account
        the broker authenticated (its ACL lets <cell>.<service> write only below the service's name)."""
        _, publisher, kind = topics.parse(topic)
        if channel.publishers != topics.EVERY_SERVICE and publisher not in channel.publishers:
            return f"{publisher!r} may not publish {kind!r}: only {', '.join(channel.publishers)} may"
        if parsed.header.source != publisher:
            return f"header.source {parsed.header.source!r} is not the publishing account {publisher!r}"
        return None

    def _stale(self, channel: topics.Channel, msg: mqtt.MQTTMessage, parsed: Message) -> str | None:
        """Why a command is not one given now: retained, or stamped too long ago (or ahead of this clock)."""
        if not channel.momentary:
            return None
        if msg.retain:
            return f"a retained {channel.kind!r} is never obeyed: commands are momentary (publish without retain)"
        age = time.time() - parsed.header.stamp
        limit = self.settings.command_max_age_s
        if age > limit:
            return (f"stale {channel.kind!r}: stamped {age:.1f} s ago, more than bus.command_max_age_s "
                    f"({limit:g} s); give the command again")
        if age < -limit:
            return f"{channel.kind!r} stamped {-age:.1f} s in the future: the publisher's clock is wrong"
        return None

    def _is_newest(self, topic: str, parsed: Message) -> bool:
        key = (parsed.header.stamp, parsed.header.seq)
        with self._lock:
            if key < self._newest.get(topic, (-math.inf, -1)):
                return False
            self._newest[topic] = key
            return True

    def _refuse(self, msg: mqtt.MQTTMessage, reason: str) -> None:
        self.errors += 1
        log.warning("%s: refused message on %s: %s", self.service, msg.topic, reason)
        excerpt = msg.payload[:200].decode("utf-8", errors="replace")
        self.publish(topics.ERROR, ErrorReport(service=self.service, topic=msg.topic, reason=reason,
                                               payload_excerpt=excerpt))

    # ---- connection callbacks (paho's network thread) ------------------------------------------------

    def _on_connect(self, client, userdata, flags, reason_code, properties) -> None:
        if reason_code.is_failure:
            log.error("%s: broker %s:%s refused the connection: %s", self.service, self.settings.host,
                      self._port, reason_code)
            return
        log.info("%s: connected to %s:%s (session present: %s)", self.service, self.settings.host,
                 self._port, flags.session_present)
        for sub in self._subscriptions:
            client.subscribe(sub.pattern, options=self._options(sub.channel))
        status = self._encode(ServiceStatus(service=self.service, availability=Availability.online))
        self._retained[self._status_topic] = (status, 1)
        for topic, (payload, qos) in list(self._retained.items()):
            if topic not in self._queued_retained:  # a queued one goes out anyway: twice, with one seq
                client.publish(topic, payload, qos=qos, retain=True)
        self._queued_retained.clear()
        self._connected_at = time.monotonic()
        self._connected.set()

    @staticmethod
    def _on_socket_open(client, userdata, sock) -> None:
        # paho leaves Nagle on: a burst of small messages (state, result, command) would then wait ~40 ms
        # for the broker's delayed ACK
        if hasattr(sock, "setsockopt"):
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def _on_connect_fail(self, client, userdata) -> None:
        log.warning("%s: broker %s:%s unreachable; retrying", self.service, self.settings.host, self._port)

    def _on_disconnect(self, client, userdata, flags, reason_code, properties) -> None:
        was_connected = self._connected.is_set()
        self._connected.clear()
        if was_connected and reason_code != 0:
            quick = time.monotonic() - self._connected_at < self.settings.reconnect_max_s + 2.0
            self._quick_drops = self._quick_drops + 1 if quick else 0
        if reason_code == _SESSION_TAKEN_OVER or self._quick_drops >= _QUICK_DROPS:
            # reconnecting would knock the other connection off in turn, for ever
            log.error("%s: another connection logs in with account %r and takes this one off the broker; not "
                      "reconnecting (one connection per account: is this service running twice?)",
                      self.service, self.account)
            self.taken_over.set()
            # paho marks the connection lost after this callback and would reconnect: stop its loop instead,
            # from another thread (the loop cannot join itself)
            threading.Thread(target=client.loop_stop, daemon=True).start()
        elif was_connected and reason_code != 0:
            log.warning("%s: lost the broker (%s); reconnecting", self.service, reason_code)
