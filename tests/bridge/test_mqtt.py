"""MQTT bridge against a real broker process (mosquitto where installed, else amqtt) and a
separate paho client of the plant that decodes the protobuf (the bytes protoc's own
generated code reads: tests/bridge/proto), checked against what was put on Zenoh."""

from __future__ import annotations

import threading
import time

import paho.mqtt.client as mqtt
import pytest

from bridge.keys import Keys
from bridge.messages import HandState, RobotCommand, RobotState
from bridge.mqtt import BrokerConfig, MqttBridge, topic_types
from bridge.proto import from_protobuf, to_protobuf
from bridge.transport import Node, TransportConfig, free_tcp_port
from scenarios.bench.broker import Broker
from tests.conftest import wait_until

CELL = "mq"


class _Plant:
    """A paho client of the plant: every message on the cell's topics, decoded."""

    def __init__(self, port: int):
        self.got: list[tuple[str, object]] = []
        self.c = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id=f"plant-{time.time_ns()}")
        self.types = topic_types(Keys(CELL))
        self.ready = threading.Event()
        self.c.on_connect = lambda c, *_: (c.subscribe(f"gesturearm/{CELL}/#"), self.ready.set())
        self.c.on_message = self._on
        self.c.connect("127.0.0.1", port)
        self.c.loop_start()

    def _on(self, _c, _u, m) -> None:
        kind = self.types.get(m.topic)
        if kind and kind != "RobotCommand":
            self.got.append((m.topic, from_protobuf(kind, m.payload)))

    def close(self) -> None:
        self.c.disconnect()
        self.c.loop_stop()


@pytest.fixture
def cell(tmp_path):
    """A broker, a perception-side node, the bridge (its own node) and a plant client."""
    mport, zport = free_tcp_port(), free_tcp_port()
    ep = f"tcp/127.0.0.1:{zport}"
    broker = Broker(mport, tmp_path)
    broker.start()
    robot = Node("robotside", TransportConfig(listen=[ep], cell=CELL))
    bnode = Node("mqtt_bridge", TransportConfig(connect=[ep], cell=CELL))
    bridge = MqttBridge(bnode, BrokerConfig(port=mport)).start()
    plant = _Plant(mport)
    try:
        assert bridge.connected.wait(10) and plant.ready.wait(10)
        assert robot.wait_for_subscriber(robot.keys.hand("right"), 10)
        assert robot.wait_for_subscriber(robot.keys.robot_state, 10)
        time.sleep(0.3)  # the plant's subscription reaches the broker
        yield broker, robot, bridge, plant
    finally:
        plant.close()
        bridge.close()
        bnode.close()
        robot.close()
        broker.stop()


def _hand(seq: int) -> HandState:
    return HandState(time.time_ns(), seq, "right", True, (0.5, 0.01 * seq, 1.0), (0.0, 0.0, 0.0, 1.0),
                     "palm", 0.9, 0.8)


def test_messages_reach_the_plant_as_protobuf_and_its_commands_reach_zenoh(cell):
    broker, robot, bridge, plant = cell
    keys = robot.keys
    sent = [_hand(i) for i in range(1, 31)]
    for m in sent:
        robot.publish(keys.hand("right"), m)
        time.sleep(0.005)
    state = RobotState(time.time_ns(), 1, (0.1,) * 7, (0.0,) * 7, (0.6, 0.0, 0.3), (0.0, 1.0, 0.0, 0.0),
                       0.0, "follow", "ok")
    robot.publish(keys.robot_state, state)
    assert wait_until(lambda: len(plant.got) >= 31)
    hands = [m for t, m in plant.got if t == keys.hand("right")]
    assert hands == sent  # every field, in order (QoS 0 on loopback loses none)
    assert [m for t, m in plant.got if t == keys.robot_state] == [state]
    assert bridge.counts["HandState"] == 30 and not bridge.dropped

    got: list[RobotCommand] = []
    from bridge.inbox import Inbox

    robot.subscribe(keys.robot_command, Inbox(RobotCommand), lambda _k, m: got.append(m))
    assert bridge.node.wait_for_subscriber(keys.robot_command, 10)
    cmd = RobotCommand(time.time_ns(), 1, "stop", "plant-hmi")
    plant.c.publish(keys.robot_command, to_protobuf(cmd), qos=1)
    plant.c.publish(keys.robot_command, b"\xff\xff not protobuf", qos=1)
    bad = RobotCommand(time.time_ns(), 2, "hold", "plant-hmi")
    plant.c.publish(keys.robot_command, to_protobuf(bad).replace(b"hold", b"dive"), qos=1)
    assert wait_until(lambda: got and sum(bridge.dropped.values()) >= 2)
    time.sleep(0.3)
    assert got == [cmd]  # only the valid one went on to the robot
    assert bridge.dropped["command_not_protobuf"] == 1 and bridge.dropped["command_out_of_range"] == 1


def test_the_bridge_drops_while_the_broker_is_gone_and_reconnects_when_it_is_back(cell):
    broker, robot, bridge, plant = cell
    keys = robot.keys
    broker.stop()
    assert wait_until(lambda: not bridge.connected.is_set())
    for i in range(1, 21):
        robot.publish(keys.hand("right"), _hand(i))
    assert wait_until(lambda: bridge.dropped["broker_down"] == 20)
    broker.start()
    assert wait_until(lambda: bridge.connected.is_set(), 20.0) and bridge.reconnects == 1
    plant.close()
    plant2 = _Plant(broker.port)
    assert plant2.ready.wait(10)
    time.sleep(0.3)
    try:
        robot.publish(keys.hand("right"), _hand(21))
        assert wait_until(lambda: plant2.got)
        assert plant2.got[0][1].seq == 21
    finally:
        plant2.close()


def test_a_broker_address_is_checked():
    assert BrokerConfig.parse("plc.local:1884").port == 1884
    assert BrokerConfig.parse("plc.local", ca_file="ca.pem").port == 8883
    for bad in ("plc.local:http", ":1883", "h:70000"):
        with pytest.raises(Exception, match="HOST:PORT"):
            BrokerConfig.parse(bad)
