"""ROS 2 bridge over real Zenoh sessions: what a ROS 2 graph behind zenoh-bridge-ros2dds
would receive, decoded with rosbags' own CDR deserialiser and ROS 2 Humble types, against
the cell's messages; and a ROS 2 String command turned into a RobotCommand."""

from __future__ import annotations

import numpy as np
from rosbags.typesys import Stores, get_typestore

from bridge.inbox import Inbox
from bridge.messages import HandState, RobotCommand, RobotState
from bridge.ros2 import JOINT_NAMES, Ros2Bridge
from bridge.transport import Node, TransportConfig, free_tcp_port
from tests.conftest import wait_until

TS = get_typestore(Stores.ROS2_HUMBLE)


def test_hands_arm_and_status_as_ros2_messages_and_a_command_back():
    ep = f"tcp/127.0.0.1:{free_tcp_port()}"
    with Node("cellside", TransportConfig(listen=[ep], cell="r2")) as cell, \
            Node("ros2_bridge", TransportConfig(connect=[ep], cell="r2")) as bnode, \
            Node("rosgraph", TransportConfig(connect=[ep], cell="r2")) as ros:
        bridge = Ros2Bridge(bnode).start()
        got: dict[str, list] = {"hand/right": [], "joint_states": [], "status": []}
        types = {"hand/right": "geometry_msgs/msg/PoseStamped", "joint_states": "sensor_msgs/msg/JointState",
                 "status": "std_msgs/msg/String"}
        for name in got:
            ros.subscribe_raw(bridge.key(name), lambda k, p, _t: got[k.split("gesturearm_ros/r2/")[1]].append(
                TS.deserialize_cdr(p, types[k.split("gesturearm_ros/r2/")[1]])))
        assert cell.wait_for_subscriber(cell.keys.hand("right"), 10)
        assert cell.wait_for_subscriber(cell.keys.robot_state, 10)
        for name in got:  # the ROS side's subscriptions have reached the bridge
            assert bnode.wait_for_subscriber(bridge.key(name), 10)
        hand = HandState(1_700_000_000_123_456_789, 1, "right", True, (0.5, -0.1, 1.2),
                         (0.0, 0.0, float(np.sqrt(0.5)), float(np.sqrt(0.5))), "palm", 0.9, 0.9)
        cell.publish(cell.keys.hand("right"), hand)
        cell.publish(cell.keys.hand("left"), HandState(1, 1, "left", False))  # not seen: no pose
        q = tuple(np.linspace(-0.5, 0.5, 7))
        state = RobotState(1_700_000_000_500_000_000, 1, q, (0.1,) * 7, (0.6, 0.0, 0.3), (0.0, 1.0, 0.0, 0.0),
                           0.0, "follow", "ok")
        cell.publish(cell.keys.robot_state, state)
        assert wait_until(lambda: all(got.values()))
        pose = got["hand/right"][0]
        assert (pose.header.stamp.sec, pose.header.stamp.nanosec) == (1_700_000_000, 123_456_789)
        assert pose.header.frame_id == "world"
        p, o = pose.pose.position, pose.pose.orientation
        assert (p.x, p.y, p.z) == hand.centre and (o.x, o.y, o.z, o.w) == hand.orientation
        js = got["joint_states"][0]
        assert list(js.name) == JOINT_NAMES and np.allclose(js.position, q) and np.allclose(js.velocity, 0.1)
        assert got["status"][0].data == "follow ok"
        assert bridge.counts["PoseStamped"] == 1

        cmds: list[RobotCommand] = []
        cell.subscribe(cell.keys.robot_command, Inbox(RobotCommand), lambda _k, m: cmds.append(m))
        assert bnode.wait_for_subscriber(cell.keys.robot_command, 10)
        assert ros.wait_for_subscriber(bridge.key("command"), 10)
        String = TS.types["std_msgs/msg/String"]
        for text in ("stop", "dance"):
            cdr = TS.serialize_cdr(String(data=text), "std_msgs/msg/String")
            ros.put_raw(bridge.key("command"), bytes(cdr))
        ros.put_raw(bridge.key("command"), b"\x00\x01")
        assert wait_until(lambda: cmds and sum(bridge.dropped.values()) >= 2)
        assert [(c.command, c.source) for c in cmds] == [("stop", "ros2")]
        assert bridge.dropped == {"command_unknown": 1, "command_not_cdr": 1}
