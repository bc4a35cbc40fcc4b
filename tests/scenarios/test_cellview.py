"""Recordings Foxglove understands: the teleop MCAP read back with the mcap library, every
Foxglove view decoded by mcap's protobuf decoder from the schema in the file, every JSON
message checked against the JSON Schema in the file (the `jsonschema` library)."""

from __future__ import annotations

import json
from collections import Counter, defaultdict

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from bridge.keys import Keys
from bridge.messages import HandState, RobotState, encode
from bridge.recording import INVALID_CHANNEL_ENCODING, Recorder, read_records
from robot.model import ArmModel
from scenarios.cellview import CellView
from scenarios.teleop import TeleopRunConfig, run_lockstep

VIEWS = {"image": "foxglove.RawImage", "depth": "foxglove.RawImage", "hands": "foxglove.SceneUpdate",
         "arm": "foxglove.SceneUpdate", "tf": "foxglove.FrameTransforms"}


@pytest.fixture(scope="module")
def teleop_mcap(tmp_path_factory, posture_model, five_state_model):
    out = tmp_path_factory.mktemp("teleop_mcap")
    run_lockstep(TeleopRunConfig(duration_s=2.0), out, mcap=True, mcap_depth=True, posture=posture_model,
                 five_state=five_state_model)
    return out / "teleop.mcap"


def test_teleop_mcap_has_foxglove_schemas_with_messages_on_unique_topics(teleop_mcap):
    keys = Keys()
    with open(teleop_mcap, "rb") as f:
        summary = make_reader(f).get_summary()
    topics = Counter(ch.topic for ch in summary.channels.values())
    assert max(topics.values()) == 1  # one channel (one schema, one encoding) a topic
    schema_of = {ch.topic: summary.schemas[ch.schema_id].name for ch in summary.channels.values()}
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    for name, schema in VIEWS.items():
        assert schema_of[keys.view(name)] == schema and counts[keys.view(name)] > 0
    for key, schema in ((keys.hand("right"), "HandState"), (keys.robot_state, "RobotState"),
                        (keys.gesture("right"), "GestureState")):
        assert schema_of[key] == schema and counts[key] > 0
    assert counts[keys.view("image")] == 60  # one a frame: 2 s at 30 Hz


def test_every_message_decodes_and_the_views_agree_with_the_messages(teleop_mcap):
    keys = Keys()
    depth_sizes, hands, tcp_by_stamp, tf_tcp = set(), defaultdict(list), {}, {}
    with open(teleop_mcap, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message in reader.iter_messages():
            if schema.encoding == "jsonschema":
                doc = json.loads(message.data)
                jsonschema.validate(doc, json.loads(schema.data))
                if doc["type"] == "RobotState":
                    tcp_by_stamp[doc["stamp_ns"]] = doc["tcp_position"]
                elif doc["type"] == "HandState" and doc["detected"]:
                    hands[doc["side"]].append(doc["centre"])
        f.seek(0)
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, pb in reader.iter_decoded_messages(
                topics=[keys.view(n) for n in ("depth", "hands", "tf")]):
            if channel.topic == keys.view("depth"):
                assert pb.encoding == "16UC1" and len(pb.data) == pb.height * pb.step
                mm = np.frombuffer(pb.data, "<u2").reshape(pb.height, pb.width)
                assert 500 < np.median(mm[mm > 0]) < 4000  # a person 0.5-4 m away, in millimetres
                depth_sizes.add((pb.width, pb.height))
            elif channel.topic == keys.view("hands"):
                for e in pb.entities:
                    side = e.id.split("/")[1]
                    p = e.spheres[0].pose.position
                    assert min(np.linalg.norm(np.subtract((p.x, p.y, p.z), c)) for c in hands[side]) < 1e-9
            else:
                t = pb.transforms[-1]
                assert t.child_frame_id == "tcp" and t.parent_frame_id == "world"
                tf_tcp[t.timestamp.seconds * 10**9 + t.timestamp.nanos] = (
                    t.translation.x, t.translation.y, t.translation.z)
    assert depth_sizes == {(224, 171)}
    assert tf_tcp and all(np.allclose(tf_tcp[s], tcp_by_stamp[s], atol=1e-9) for s in tf_tcp)


def test_invalid_payloads_get_a_channel_of_their_own_and_replay_on_their_key(tmp_path):
    keys = Keys("c1")
    path = tmp_path / "r.mcap"
    with Recorder(path) as rec:
        view = CellView([rec], keys, workspace=((0, 0, 0), (1, 1, 1)))
        ok = HandState(stamp_ns=5, seq=1, side="right", detected=True, centre=(0.5, 0.0, 0.4),
                       posture="palm")
        view.on_payload(keys.hand("right"), encode(ok), 10)
        view.on_payload(keys.hand("right"), b'{"v": 1, "type": "HandState"}', 11)
        view.on_message(keys.robot_state, RobotState(
            stamp_ns=12, seq=1, q=tuple(ArmModel().q_home()), dq=(0.0,) * 7, tcp_position=(0.6, 0, 0.3),
            tcp_orientation=(0, 1, 0, 0), gripper=0.0, mode="follow", status="ok"), 12)
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    chans = {ch.topic: ch for ch in summary.channels.values()}
    bad = chans[keys.hand("right") + "/_invalid"]
    assert bad.message_encoding == INVALID_CHANNEL_ENCODING and bad.schema_id == 0
    assert chans[keys.hand("right")].message_encoding == "json"
    recs = list(read_records(path))
    assert [r.key for r in recs if r.schema == ""] == [keys.hand("right")]  # replayed where it came
    assert view.counts["invalid"] == 1 and view.counts["view/hands"] == 1 and view.counts["view/arm"] == 1
