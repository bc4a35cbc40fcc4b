"""The live Foxglove server, seen by a plain WebSocket client speaking Foxglove's protocol
(`websockets`): it advertises the channels with their schemas, and a subscriber receives
the messages, JSON as sent and protobuf that google.protobuf decodes from the advertised
schema."""

from __future__ import annotations

import base64
import json
import struct

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.sync.client import connect

from bridge.errors import GesturearmError
from bridge.foxglove import LiveServer
from bridge.keys import Keys
from bridge.messages import HandState, RobotState, decode
from robot.link_frames import LinkFrames
from scenarios.cellview import CellView


def _decoder(channel: dict):
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for fd in fds.file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


def _recv_json(ws, op: str) -> dict:
    for _ in range(20):
        m = ws.recv(timeout=5)
        if isinstance(m, str) and json.loads(m)["op"] == op:
            return json.loads(m)
    raise AssertionError(f"no {op}")


def test_a_websocket_client_gets_the_channels_and_the_messages():
    keys = Keys("live")
    links = LinkFrames()
    hand = HandState(stamp_ns=5, seq=1, side="right", detected=True, centre=(0.5, 0.1, 0.4), posture="fist")
    q = links.arm.q_home()
    state = RobotState(stamp_ns=7, seq=1, q=tuple(q), dq=(0.0,) * 7, tcp_position=(0.6, 0.0, 0.32),
                       tcp_orientation=(0.0, 1.0, 0.0, 0.0), gripper=0.0, mode="follow", status="ok")
    with LiveServer(0) as server:
        view = CellView([server], keys, links=links, view_hz=0)  # every arm state redrawn
        view.on_message(keys.hand("right"), hand, 1)  # the channels exist once logged to
        view.on_message(keys.robot_state, state, 2)
        with connect(f"ws://127.0.0.1:{server.port}", subprotocols=["foxglove.sdk.v1"],
                     open_timeout=5) as ws:
            assert _recv_json(ws, "serverInfo")
            chans = {c["topic"]: c for c in _recv_json(ws, "advertise")["channels"]}
            assert chans[keys.hand("right")]["schemaName"] == "HandState"
            assert chans[keys.view("hands")]["schemaName"] == "foxglove.SceneUpdate"
            assert chans[keys.view("tf")]["schemaName"] == "foxglove.FrameTransforms"
            want = [keys.hand("right"), keys.view("hands"), keys.view("tf")]
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": i, "channelId": chans[t]["id"]} for i, t in enumerate(want)]}))
            got: dict[str, bytes] = {}
            for _ in range(50):  # logged until the subscription has taken (bounded)
                view.on_message(keys.hand("right"), hand, 3)
                view.on_message(keys.robot_state, state, 3)
                try:
                    while True:
                        b = ws.recv(timeout=0.1)
                        if isinstance(b, bytes) and b[0] == 1:
                            sub, _t = struct.unpack_from("<IQ", b, 1)
                            got[want[sub]] = b[13:]
                except TimeoutError:
                    pass
                if len(got) == len(want):
                    break
    assert decode(got[keys.hand("right")]) == hand
    scene = _decoder(chans[keys.view("hands")]).FromString(got[keys.view("hands")])
    p = scene.entities[0].spheres[0].pose.position
    assert scene.entities[0].id == "hand/right" and (p.x, p.y, p.z) == hand.centre
    tf = _decoder(chans[keys.view("tf")]).FromString(got[keys.view("tf")])
    tcp = [t for t in tf.transforms if t.child_frame_id == "tcp"][0]
    # the arm's own forward kinematics puts the TCP where the controller said it was
    assert np.allclose((tcp.translation.x, tcp.translation.y, tcp.translation.z),
                       links.arm.fk(q).translation, atol=1e-9)


def test_a_port_in_use_gives_a_named_error():
    with LiveServer(0) as first, pytest.raises(GesturearmError, match=str(first.port)):
        LiveServer(first.port)
