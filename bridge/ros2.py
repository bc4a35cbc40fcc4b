"""The cell for a ROS 2 graph, through zenoh-bridge-ros2dds: CDR on the keys it maps.

zenoh-bridge-ros2dds maps the ROS 2 topic `/a/b` to the Zenoh key `a/b` and carries the
DDS payload (CDR, with its 4-byte encapsulation header) unchanged. So this bridge puts
CDR-encoded ROS 2 messages (rosbags' typestore, ROS 2 Humble definitions) on
`<prefix>/...` keys, and a ROS 2 node behind zenoh-bridge-ros2dds sees them as topics:

- `/<prefix>/hand/left|right`, geometry_msgs/msg/PoseStamped: each detected HandState
  (header.frame_id = its frame);
- `/<prefix>/joint_states`, sensor_msgs/msg/JointState: RobotState's `iiwa_joint_1..7`,
  q [rad], dq [rad/s];
- `/<prefix>/status`, std_msgs/msg/String: RobotState's "<mode> <status>";
- `/<prefix>/command` (in), std_msgs/msg/String: "follow", "hold", "home" or "stop",
  put on Zenoh as a RobotCommand.

`<prefix>` is `gesturearm_ros/<cell>` by default: outside `gesturearm/<cell>/**`, so the
cell's own subscribers never see CDR. Commands are validated as any RobotCommand; bad
CDR or an unknown command is dropped and counted.
"""

from __future__ import annotations

import logging
import time
from collections import Counter

from rosbags.typesys import Stores, get_typestore

from bridge import codec
from bridge.messages import COMMANDS, HandState, InvalidMessage, RobotCommand, RobotState
from bridge.transport import Node

log = logging.getLogger(__name__)
JOINT_NAMES = [f"iiwa_joint_{i}" for i in range(1, 8)]
POSE, JOINTS, STRING = "geometry_msgs/msg/PoseStamped", "sensor_msgs/msg/JointState", "std_msgs/msg/String"


class RosCdr:
    """Our messages as ROS 2 CDR (and a command back), with rosbags' ROS 2 Humble types."""

    def __init__(self):
        self.ts = get_typestore(Stores.ROS2_HUMBLE)
        t = self.ts.types
        self._Time, self._Header = t["builtin_interfaces/msg/Time"], t["std_msgs/msg/Header"]
        self._Pose, self._PoseStamped = t["geometry_msgs/msg/Pose"], t[POSE]
        self._Point, self._Quat = t["geometry_msgs/msg/Point"], t["geometry_msgs/msg/Quaternion"]
        self._JointState, self._String = t[JOINTS], t[STRING]

    def _header(self, stamp_ns: int, frame_id: str):
        return self._Header(stamp=self._Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000),
                            frame_id=frame_id)

    def pose(self, h: HandState) -> bytes:
        """A detected hand as PoseStamped."""
        x, y, z = h.centre
        qx, qy, qz, qw = h.orientation
        msg = self._PoseStamped(header=self._header(h.stamp_ns, h.frame_id), pose=self._Pose(
            position=self._Point(x=x, y=y, z=z), orientation=self._Quat(x=qx, y=qy, z=qz, w=qw)))
        return bytes(self.ts.serialize_cdr(msg, POSE))

    def joints(self, s: RobotState) -> bytes:
        """The arm as JointState."""
        import numpy as np

        msg = self._JointState(header=self._header(s.stamp_ns, "world"), name=JOINT_NAMES,
                               position=np.asarray(s.q, dtype=np.float64),
                               velocity=np.asarray(s.dq, dtype=np.float64),
                               effort=np.zeros(0, dtype=np.float64))
        return bytes(self.ts.serialize_cdr(msg, JOINTS))

    def string(self, text: str) -> bytes:
        """A std_msgs/String."""
        return bytes(self.ts.serialize_cdr(self._String(data=text), STRING))

    def read_string(self, data: bytes) -> str:
        """The text of a std_msgs/String in CDR (ValueError-like errors on bad bytes)."""
        return self.ts.deserialize_cdr(data, STRING).data


class Ros2Bridge:
    """Republish the cell for ROS 2 (CDR on the keys zenoh-bridge-ros2dds maps)."""

    def __init__(self, node: Node, prefix: str | None = None):
        self.node = node
        self.keys = node.keys
        self.prefix = prefix or f"gesturearm_ros/{self.keys.cell}"
        self.cdr = RosCdr()
        self.counts: Counter[str] = Counter()
        self.dropped: Counter[str] = Counter()

    def key(self, name: str) -> str:
        """The Zenoh key of ROS 2 topic `/<prefix>/<name>`."""
        return f"{self.prefix}/{name}"

    def start(self) -> Ros2Bridge:
        """Forward from now on."""
        for side in ("left", "right"):
            self.node.subscribe_raw(self.keys.hand(side), self._on_message)
        self.node.subscribe_raw(self.keys.robot_state, self._on_message)
        self.node.subscribe_raw(self.key("command"), self._on_command)
        return self

    def stats(self) -> dict:
        """What was forwarded and dropped, by kind."""
        return {"forwarded": dict(self.counts), "dropped": dict(self.dropped)}

    def _on_message(self, key: str, payload: bytes, _t_ns: int) -> None:
        try:
            msg = codec.decode(payload)
        except InvalidMessage as exc:
            self.dropped[f"invalid_{exc.reason}"] += 1
            return
        if isinstance(msg, HandState):
            if msg.detected:
                self.node.put_raw(self.key(f"hand/{msg.side}"), self.cdr.pose(msg))
                self.counts["PoseStamped"] += 1
        elif isinstance(msg, RobotState):
            self.node.put_raw(self.key("joint_states"), self.cdr.joints(msg))
            self.node.put_raw(self.key("status"), self.cdr.string(f"{msg.mode} {msg.status}"))
            self.counts["JointState"] += 1
            self.counts["String"] += 1

    def _on_command(self, _key: str, payload: bytes, _t_ns: int) -> None:
        try:
            text = self.cdr.read_string(payload).strip()
        except Exception as exc:  # noqa: BLE001 - rosbags raises several kinds on bad CDR
            self.dropped["command_not_cdr"] += 1
            log.warning("bad CDR on %s: %s", self.key("command"), exc)
            return
        if text not in COMMANDS:
            self.dropped["command_unknown"] += 1
            log.warning("unknown command %r from ROS 2 (known: %s)", text[:40], ", ".join(COMMANDS))
            return
        # seq from the clock, as `gesturearm command`'s: commands of both are newer than the last
        self.node.publish(self.keys.robot_command,
                          RobotCommand(time.time_ns(), time.time_ns() // 1000, text, "ros2"), check=True)
        self.counts["RobotCommand"] += 1
