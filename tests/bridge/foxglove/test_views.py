"""Foxglove views, decoded by google.protobuf from the SDK's own schema: units, frames and
what is drawn against the inputs."""

from __future__ import annotations

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from bridge.foxglove import views
from bridge.messages import HandState, RobotState


def _decode(msg):
    schema = msg.get_schema()
    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(bytes(schema.data)).file:
        pool.Add(fd)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    return cls.FromString(msg.encode())


def test_depth_becomes_millimetres_and_holes_stay_holes():
    depth = np.array([[0.5, np.nan, 1.2341], [0.0, 3.9999, 70.0]], np.float32)
    pb = _decode(views.depth_image(depth, 1_500_000_007))
    assert (pb.encoding, pb.width, pb.height, pb.step, pb.frame_id) == ("16UC1", 3, 2, 6, "camera")
    assert (pb.timestamp.seconds, pb.timestamp.nanos) == (1, 500_000_007)
    mm = np.frombuffer(pb.data, "<u2").reshape(2, 3)
    assert mm.tolist() == [[500, 0, 1234], [0, 4000, 65535]]  # beyond 65.535 m: clipped


def test_a_picture_keeps_its_pixels():
    img = np.random.default_rng(0).integers(0, 255, (4, 5, 3), dtype=np.uint8)
    pb = _decode(views.image(img, 0))
    assert pb.encoding == "bgr8" and np.array_equal(np.frombuffer(pb.data, np.uint8).reshape(4, 5, 3), img)


def test_only_detected_hands_are_drawn_in_their_posture_colour():
    hands = [HandState(stamp_ns=1, seq=1, side="left", detected=False),
             HandState(stamp_ns=1, seq=1, side="right", detected=True, centre=(0.4, -0.2, 1.0),
                       posture="palm")]
    pb = _decode(views.hands_scene(hands))
    assert [e.id for e in pb.entities] == ["hand/right"]
    s = pb.entities[0].spheres[0]
    assert (s.pose.position.x, s.pose.position.y, s.pose.position.z) == (0.4, -0.2, 1.0)
    assert s.color.g > s.color.r  # an open palm is green


def test_the_arm_line_goes_through_its_points_and_the_workspace_box_spans_it():
    pts = (0.0, 0.0, 0.0, 0.0, 0.0, 0.36, 0.6, 0.0, 0.3)
    state = RobotState(stamp_ns=2, seq=1, q=(0.0,) * 7, dq=(0.0,) * 7, tcp_position=(0.6, 0.0, 0.3),
                       tcp_orientation=(0.0, 1.0, 0.0, 0.0), gripper=0.0, mode="follow",
                       status="workspace_bound", arm_points=pts)
    pb = _decode(views.arm_scene(state, workspace=((0.15, -0.75, 0.0), (0.95, 0.75, 1.1))))
    arm, box = pb.entities
    assert [(p.x, p.y, p.z) for p in arm.lines[0].points] == [pts[i:i + 3] for i in range(0, 9, 3)]
    assert arm.lines[0].color.r > 0.8 and arm.lines[0].color.g < 0.2  # not ok: red
    c, size = box.cubes[0].pose.position, box.cubes[0].size
    assert np.allclose((c.x, c.y, c.z, size.x, size.y, size.z), (0.55, 0.0, 0.55, 0.8, 1.5, 1.1))
