"""`gesturearm mqtt-bridge` and `gesturearm ros2-bridge`: the cell for the plant's systems."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from bridge.errors import GesturearmError
from bridge.transport import add_transport_args, transport_from_args


def _password(args: argparse.Namespace) -> str | None:
    if args.password_file:
        try:
            return Path(args.password_file).read_text().strip()
        except OSError as exc:
            raise GesturearmError(f"--password-file {args.password_file}: {exc}") from exc
    return os.environ.get("GESTUREARM_MQTT_PASSWORD")


def _run(args: argparse.Namespace, name: str, make) -> int:
    from bridge.transport import Node
    from scenarios.cli.bridge import stop_event

    stop = stop_event()
    with Node(name, transport_from_args(args)) as node:
        bridge = make(node)
        try:
            print(f"{name} running for cell {node.keys.cell}"
                  + (f" for {args.duration} s" if args.duration else " (Ctrl-C to stop)"), flush=True)
            stop.wait(args.duration)
        finally:
            if hasattr(bridge, "close"):
                bridge.close()
        summary = bridge.stats()
    if args.summary:
        Path(args.summary).parent.mkdir(parents=True, exist_ok=True)
        Path(args.summary).write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary))
    return 0


def _mqtt_bridge(args: argparse.Namespace) -> int:
    from bridge.mqtt import BrokerConfig, MqttBridge

    if bool(args.tls_cert) != bool(args.tls_key):
        raise GesturearmError("--tls-cert and --tls-key go together (a client certificate and its key)")
    if args.tls_cert and not args.tls_ca:
        raise GesturearmError("--tls-cert needs --tls-ca (the broker's CA)")
    broker = BrokerConfig.parse(args.broker, username=args.username, password=_password(args),
                                ca_file=args.tls_ca, cert_file=args.tls_cert, key_file=args.tls_key)
    return _run(args, "mqtt_bridge", lambda node: MqttBridge(node, broker, qos=args.qos).start())


def _ros2_bridge(args: argparse.Namespace) -> int:
    from bridge.ros2 import Ros2Bridge

    return _run(args, "ros2_bridge", lambda node: Ros2Bridge(node, args.prefix).start())


def add_interop_commands(sub: argparse._SubParsersAction) -> None:
    """`mqtt-bridge` and `ros2-bridge`."""
    p = sub.add_parser("mqtt-bridge", help="the cell's messages on MQTT as protobuf, commands back",
                       description="Publishes HandState, GestureState, AssemblyStep, RobotState and "
                       "CellState as gesturearm.v1 protobuf messages (bridge/proto/gesturearm.proto) on "
                       "MQTT topics equal to their Zenoh keys (gesturearm/<cell>/...), and puts the "
                       "RobotCommands it receives on gesturearm/<cell>/robot/command (protobuf, "
                       "validated) on Zenoh. Reconnects by itself; what arrives while the broker is "
                       "gone is dropped and counted. Restrict who may publish the command topic in "
                       "the broker's ACL (docs/interop.md).")
    p.add_argument("--broker", default="127.0.0.1:1883",
                   help="HOST:PORT (default %(default)s; without a port 1883, 8883 with TLS)")
    p.add_argument("--username", default=None, help="MQTT user")
    p.add_argument("--password-file", default=None,
                   help="a file holding the MQTT password (else $GESTUREARM_MQTT_PASSWORD)")
    p.add_argument("--tls-ca", default=None, help="the broker's CA certificate (turns TLS on)")
    p.add_argument("--tls-cert", default=None, help="this client's certificate (mutual TLS)")
    p.add_argument("--tls-key", default=None, help="this client's key")
    p.add_argument("--qos", type=int, default=0, choices=[0, 1], help="MQTT QoS of what it publishes")
    p.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    p.add_argument("--summary", default=None, help="write the counts (forwarded, dropped) here")
    add_transport_args(p)
    p.set_defaults(func=_mqtt_bridge)

    p = sub.add_parser("ros2-bridge", help="the cell as ROS 2 messages (CDR) for zenoh-bridge-ros2dds",
                       description="Republishes each detected hand as geometry_msgs/PoseStamped, the arm "
                       "as sensor_msgs/JointState and its mode and status as std_msgs/String, CDR-encoded, "
                       "on the Zenoh keys zenoh-bridge-ros2dds maps to ROS 2 topics "
                       "(/<prefix>/hand/right, /<prefix>/joint_states, /<prefix>/status), and turns a "
                       "std_msgs/String on /<prefix>/command (follow, hold, home, stop) into a "
                       "RobotCommand. See docs/interop.md.")
    p.add_argument("--prefix", default=None, help="ROS 2 topic prefix (default gesturearm_ros/<cell>)")
    p.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    p.add_argument("--summary", default=None, help="write the counts (forwarded, dropped) here")
    add_transport_args(p)
    p.set_defaults(func=_ros2_bridge)
