"""Protobuf messages against protoc itself: the shipped descriptor set is what protoc makes
of the .proto, and the code protoc generates (as a plant system would) reads our bytes."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from bridge.messages import InvalidMessage
from bridge.proto import descriptor_set, from_protobuf, message_class, to_protobuf
from bridge.proto.compile import PROTO, compile_descriptors
from tests.bridge.test_messages import EXAMPLES


def test_the_shipped_descriptor_set_is_protocs_compilation_of_the_proto():
    assert descriptor_set() == compile_descriptors(PROTO)


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """gesturearm_pb2 as protoc generates it for a consumer (python_out)."""
    out = tmp_path_factory.mktemp("pb2")
    r = subprocess.run([sys.executable, "-m", "grpc_tools.protoc", f"-I{PROTO.parent}",
                        f"--python_out={out}", str(PROTO)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    sys.path.insert(0, str(out))
    try:
        yield importlib.import_module("gesturearm_pb2")
    finally:
        sys.path.remove(str(out))


@pytest.mark.parametrize("msg", EXAMPLES, ids=lambda m: m.TYPE)
def test_generated_code_reads_every_field_and_our_decoder_gives_the_message_back(msg, generated):
    data = to_protobuf(msg)
    pb = getattr(generated, msg.TYPE).FromString(data)
    assert pb.v == 1 and pb.stamp_ns == msg.stamp_ns and pb.seq == msg.seq
    for name, value in vars(msg).items():
        got = getattr(pb, name)
        if isinstance(value, tuple):
            assert tuple(got) == value
        elif isinstance(value, dict):
            assert dict(got) == value
        elif value is None:
            assert len(got) == 0
        else:
            assert got == value
    assert from_protobuf(msg.TYPE, data) == msg
    assert from_protobuf(msg.TYPE, pb.SerializeToString()) == msg  # what a consumer sends back


def test_bad_protobuf_is_refused_with_a_reason():
    hand = EXAMPLES[0]
    cls = message_class("HandState")
    bad = cls.FromString(to_protobuf(hand))
    for change, reason in ((dict(v=2), "unknown_version"), (dict(posture="open"), "out_of_range"),
                           (dict(posture_confidence=1.5), "out_of_range")):
        pb = cls()
        pb.CopyFrom(bad)
        for k, val in change.items():
            setattr(pb, k, val)
        with pytest.raises(InvalidMessage) as err:
            from_protobuf("HandState", pb.SerializeToString())
        assert err.value.reason == reason
    pb = cls()
    pb.CopyFrom(bad)
    del pb.orientation[:]
    pb.orientation.extend([0.0, 0.0, 0.0, 0.5])
    with pytest.raises(InvalidMessage, match="bad_quaternion"):
        from_protobuf("HandState", pb.SerializeToString())
    with pytest.raises(InvalidMessage, match="not_protobuf"):
        from_protobuf("HandState", b"\xff\xff\xff\xff")
    with pytest.raises(InvalidMessage, match="unknown_type"):
        message_class("Banana")
