"""The cell on MQTT: its messages out as protobuf, RobotCommands in (paho-mqtt).

Topics mirror the Zenoh keys (`gesturearm/<cell>/perception/hand/right`, ...,
`gesturearm/<cell>/robot/state`); payloads are the `gesturearm.v1` protobuf messages of
`bridge/proto/gesturearm.proto`, one type per topic (`TOPIC_TYPES`). The other way, a
RobotCommand put on `gesturearm/<cell>/robot/command` is validated (the wire's rules)
and published on Zenoh; nothing else is taken from MQTT.

The bridge is a node of its own: it never blocks the controller. paho's network thread
sends; a sample that arrives while the broker is gone is dropped and counted
(`dropped["broker_down"]`), as are invalid ones, and paho reconnects on its own
(`reconnects`). Who may put commands is the broker's to decide: give the bridge a
client certificate or a user (`--tls-*`, `--username`) and let the broker's ACL allow
the command topic only to authenticated operators (docs/interop.md).
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from dataclasses import dataclass

import paho.mqtt.client as mqtt

from bridge import codec
from bridge.errors import GesturearmError
from bridge.keys import Keys
from bridge.messages import InvalidMessage
from bridge.proto import from_protobuf, to_protobuf
from bridge.transport import Node

log = logging.getLogger(__name__)


def topic_types(keys: Keys) -> dict[str, str]:
    """MQTT topic -> message type, for one cell (topics are the Zenoh keys)."""
    out = {keys.hand(s): "HandState" for s in ("left", "right")}
    out.update({keys.gesture(s): "GestureState" for s in ("left", "right")})
    out.update({keys.assembly: "AssemblyStep", keys.robot_state: "RobotState",
                keys.cell_state: "CellState", keys.robot_command: "RobotCommand"})
    return out


@dataclass(frozen=True)
class BrokerConfig:
    """Where the broker is and how to log in."""

    host: str = "127.0.0.1"
    port: int = 1883
    username: str | None = None
    password: str | None = None
    ca_file: str | None = None  # TLS: the broker's CA (enables TLS)
    cert_file: str | None = None  # TLS client certificate (mutual TLS)
    key_file: str | None = None
    keepalive_s: int = 10

    @classmethod
    def parse(cls, broker: str, **kw) -> BrokerConfig:
        """`HOST:PORT` (or `HOST`: port 1883, 8883 with TLS)."""
        host, _, port = broker.rpartition(":") if ":" in broker else (broker, "", "")
        tls = kw.get("ca_file") is not None
        try:
            p = int(port) if port else (8883 if tls else 1883)
        except ValueError as exc:
            raise GesturearmError(f"--broker must be HOST:PORT, got {broker!r}") from exc
        if not host or not 0 < p < 65536:
            raise GesturearmError(f"--broker must be HOST:PORT, got {broker!r}")
        return cls(host=host, port=p, **kw)


class MqttBridge:
    """Forward the cell's messages from Zenoh to MQTT (protobuf), commands back."""

    def __init__(self, node: Node, broker: BrokerConfig, client_id: str = "", qos: int = 0,
                 max_queued: int = 1000):
        self.node = node
        self.broker = broker
        self.keys = node.keys
        self.types = topic_types(self.keys)
        self.qos = qos
        self.counts: Counter[str] = Counter()  # forwarded, by type
        self.dropped: Counter[str] = Counter()
        self.commands = 0
        self.reconnects = 0
        self.connected = threading.Event()
        self._ever_connected = False
        self._client = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2,
                                   client_id=client_id or f"gesturearm-{self.keys.cell}-{time.time_ns()}")
        c = self._client
        if broker.username is not None:
            c.username_pw_set(broker.username, broker.password)
        if broker.ca_file is not None:
            c.tls_set(ca_certs=broker.ca_file, certfile=broker.cert_file, keyfile=broker.key_file)
        c.max_queued_messages_set(max_queued)
        c.reconnect_delay_set(min_delay=1, max_delay=4)
        c.on_connect = self._on_connect
        c.on_disconnect = self._on_disconnect
        c.on_message = self._on_message

    # -- lifecycle ---------------------------------------------------------------------------
    def start(self) -> MqttBridge:
        """Connect (in the background: the broker may come later) and start forwarding."""
        try:
            self._client.connect_async(self.broker.host, self.broker.port, self.broker.keepalive_s)
        except (OSError, ValueError) as exc:
            raise GesturearmError(f"MQTT broker {self.broker.host}:{self.broker.port}: {exc}") from exc
        self._client.loop_start()
        self.node.subscribe_raw(self.keys.all, self._on_zenoh)
        return self

    def close(self) -> None:
        """Disconnect and stop paho's thread."""
        self._client.disconnect()
        self._client.loop_stop()

    def __enter__(self) -> MqttBridge:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    def stats(self) -> dict:
        """What was forwarded and dropped, by kind."""
        return {"forwarded": dict(self.counts), "dropped": dict(self.dropped),
                "commands_in": self.commands, "reconnects": self.reconnects,
                "connected": self.connected.is_set()}

    # -- MQTT side ---------------------------------------------------------------------------
    def _on_connect(self, client, _userdata, _flags, reason_code, _props) -> None:
        if reason_code.is_failure:
            log.warning("MQTT broker refused the connection: %s", reason_code)
            return
        if self._ever_connected:
            self.reconnects += 1
        self._ever_connected = True
        client.subscribe(self.keys.robot_command, qos=1)
        self.connected.set()
        log.info("MQTT connected to %s:%d", self.broker.host, self.broker.port)

    def _on_disconnect(self, _client, _userdata, _flags, reason_code, _props) -> None:
        self.connected.clear()
        log.warning("MQTT disconnected (%s); reconnecting", reason_code)

    def _on_message(self, _client, _userdata, message) -> None:
        if message.topic != self.keys.robot_command:
            self.dropped["unexpected_topic"] += 1
            return
        try:
            cmd = from_protobuf("RobotCommand", message.payload)
        except InvalidMessage as exc:
            self.dropped[f"command_{exc.reason}"] += 1
            log.warning("invalid RobotCommand from MQTT: %s", exc)
            return
        self.commands += 1
        self.node.publish(self.keys.robot_command, cmd)

    # -- Zenoh side --------------------------------------------------------------------------
    def _on_zenoh(self, key: str, payload: bytes, _t_ns: int) -> None:
        kind = self.types.get(key)
        if kind is None or kind == "RobotCommand":  # commands only come in from MQTT
            return
        try:
            msg = codec.decode(payload)
        except InvalidMessage as exc:
            self.dropped[f"invalid_{exc.reason}"] += 1
            return
        if msg.TYPE != kind:
            self.dropped["unexpected_type"] += 1
            return
        if not self.connected.is_set():
            self.dropped["broker_down"] += 1
            return
        info = self._client.publish(key, to_protobuf(msg), qos=self.qos)
        if info.rc == mqtt.MQTT_ERR_SUCCESS:
            self.counts[kind] += 1
        else:
            self.dropped["queue_full" if info.rc == mqtt.MQTT_ERR_QUEUE_SIZE else "broker_down"] += 1
