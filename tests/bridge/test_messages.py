"""Wire schema: round trips of every type; every invalid class dropped and counted; fuzz."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bridge.inbox import Inbox
from bridge.messages import (
    MAX_PAYLOAD_BYTES,
    AssemblyStep,
    CellState,
    GestureState,
    HandState,
    InvalidMessage,
    RobotCommand,
    RobotState,
    decode,
    encode,
    to_dict,
)

S = math.sqrt(0.5)
EXAMPLES = [
    HandState(10, 1, "right", True, (0.5, -0.2, 1.1), (0.0, 0.0, S, S), "palm", 0.9, 0.8),
    HandState(11, 2, "left", False),
    GestureState(12, 3, "right", "pointing", {"pointing": 0.9, "idle": 0.1},
                 (0.1, 0.2, 1.4), (1.0, 0.0, 0.0)),
    GestureState(13, 4, "left", "idle", {"idle": 1.0}),
    AssemblyStep(14, 5, "G3", 2, 0.95, 0.4),
    RobotState(15, 6, tuple(np.linspace(-1, 1, 7)), (0.0,) * 7, (0.6, 0.0, 0.3),
               (0.0, 1.0, 0.0, 0.0), 0.03, "servo", "ok", 14),
    RobotCommand(16, 7, "hold", "test"),
    CellState(17, 8, "fetching", "idle", "anticipate", "anticipative", 3, 0, job="c3->right"),
    CellState(18, 9, "idle", "idle", "out_of_order", "reactive", 5, 1, True, "plan keeps the task"),
]


@pytest.mark.parametrize("msg", EXAMPLES, ids=lambda m: m.TYPE)
def test_every_message_round_trips_through_json(msg):
    payload = encode(msg)
    assert decode(payload) == msg
    assert json.loads(payload)["v"] == 1 and json.loads(payload)["type"] == msg.TYPE


def _payload(msg, **changes) -> bytes:
    d = to_dict(msg)
    for k, v in changes.items():
        if v is KeyError:
            d.pop(k)
        else:
            d[k] = v
    return json.dumps(d).encode()


HAND = EXAMPLES[0]
BAD = [
    ("unknown_version", _payload(HAND, v=2)),
    ("unknown_type", _payload(HAND, type="Banana")),
    ("wrong_type", _payload(HAND, seq="7")),
    ("wrong_type", _payload(HAND, detected=1)),
    ("wrong_type", _payload(HAND, centre=[0.0, 1.0])),
    ("missing_field", _payload(HAND, side=KeyError)),
    ("unknown_field", _payload(HAND, colour="red")),
    ("not_finite", _payload(HAND, centre=[float("nan"), 0.0, 1.0])),
    ("not_finite", _payload(HAND, posture_confidence=float("inf"))),
    ("bad_quaternion", _payload(HAND, orientation=[0.0, 0.0, 0.0, 0.99])),
    ("out_of_range", _payload(HAND, centre=[0.0, 0.0, 1e6])),
    ("out_of_range", _payload(HAND, side="middle")),
    ("out_of_range", _payload(HAND, stamp_ns=-1)),
    ("oversized", b"{" + b" " * MAX_PAYLOAD_BYTES + b"}"),
    ("not_json", b"\xff\xfe not json"),
    ("not_an_object", b"[1, 2, 3]"),
    ("out_of_range", _payload(EXAMPLES[-1], step_index=8)),
    ("out_of_range", _payload(EXAMPLES[-1], state="dancing")),
]


@pytest.mark.parametrize("reason, payload", BAD, ids=[b[0] for b in BAD])
def test_invalid_payload_is_rejected_with_its_reason(reason, payload):
    with pytest.raises(InvalidMessage) as exc:
        decode(payload)
    assert exc.value.reason == reason


def test_inbox_drops_and_counts_every_invalid_class_and_keeps_the_last_good():
    inbox = Inbox(HandState)
    key = "gesturearm/t/perception/hand/right"
    assert inbox.offer(key, encode(HAND)) == HAND
    for _, payload in BAD:
        assert inbox.offer(key, payload) is None
    expected = {}
    for reason, _ in BAD:
        expected[reason] = expected.get(reason, 0) + 1
    assert dict(inbox.dropped) == expected
    assert inbox.latest(key) == HAND


def test_duplicate_or_older_seq_is_dropped_as_stale():
    inbox = Inbox(HandState)
    key = "k"
    assert inbox.offer(key, encode(HAND)) is not None
    assert inbox.offer(key, encode(HAND)) is None  # same seq
    older = HandState(5, 0, "right", False)
    assert inbox.offer(key, encode(older)) is None
    assert inbox.dropped["stale_seq"] == 2
    assert inbox.offer("other", encode(older)) is not None  # seq is per key


def test_wrong_type_for_the_key_is_dropped():
    inbox = Inbox(HandState)
    assert inbox.offer("k", encode(EXAMPLES[-1])) is None
    assert inbox.dropped["unexpected_type"] == 1


def test_fuzz_random_bytes_and_json_never_raise_out_of_the_inbox():
    rng = np.random.default_rng(42)
    inbox = Inbox()
    base = [to_dict(m) for m in EXAMPLES]
    junk = [None, True, -1, 2**70, 1e308, "x" * 300, [], {}, [float("nan")], {"a": [1]}]
    for i in range(3000):
        if i % 3 == 0:
            payload = rng.bytes(int(rng.integers(0, 300)))
        else:
            d = dict(base[int(rng.integers(len(base)))])
            for _ in range(int(rng.integers(1, 4))):
                k = list(d)[int(rng.integers(len(d)))]
                d[k] = junk[int(rng.integers(len(junk)))]
            payload = json.dumps(d).encode()
        inbox.offer(f"k{i}", payload)  # must not raise
    assert sum(inbox.dropped.values()) + inbox.accepted == 3000
    assert inbox.dropped.get("internal_error", 0) == 0


def test_sender_refuses_to_encode_an_invalid_message():
    with pytest.raises(InvalidMessage, match="not_finite"):
        encode(HandState(1, 1, "left", True, (float("nan"), 0.0, 0.0)))


def test_every_encoded_message_fits_its_published_json_schema():
    """The schema written into MCAP files, checked by an independent validator."""
    jsonschema = pytest.importorskip("jsonschema")
    from bridge.jsonschema import schema_for
    from bridge.messages import MESSAGE_TYPES

    examples = [
        HandState(1, 2, "left", True, (0.1, 0.2, 1.3), (0.0, 0.0, 0.0, 1.0), "fist", 0.7, 0.8),
        GestureState(3, 4, "right", "pointing", {"pointing": 0.9}, (0.1, 0.2, 1.4), (1.0, 0.0, 0.0)),
        GestureState(3, 5, "right", "idle"),
        AssemblyStep(5, 6, "G3", 2, 0.9, 0.4),
        RobotState(7, 8, (0.0,) * 7, (0.0,) * 7, (0.6, 0.0, 0.3), (1.0, 0.0, 0.0, 0.0), 0.03,
                   "servo", "ok", 5),
        RobotCommand(9, 10, "hold"),
        CellState(11, 12, "paused", "idle", "operator_away", "anticipative", 2, 0, True, "no fetch"),
    ]
    assert {type(m) for m in examples} == set(MESSAGE_TYPES.values())
    for msg in examples:
        schema = schema_for(type(msg))
        jsonschema.Draft202012Validator.check_schema(schema)
        jsonschema.validate(json.loads(encode(msg)), schema)
    bad = json.loads(encode(examples[0]))
    bad["posture"] = "claw"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema_for(HandState))


@pytest.mark.parametrize("trays", [[1], [1, 0, 1], [2, 0], [True, False], [0.0, 1.0], "10"])
def test_robot_state_tray_parts_are_checked(trays):
    ok = RobotState(7, 8, (0.0,) * 7, (0.0,) * 7, (0.6, 0.0, 0.3), (0.0, 0.0, 0.0, 1.0),
                    0.03, "servo", "ok", tray_parts=(1, 0))
    assert decode(encode(ok)).tray_parts == (1, 0)
    d = to_dict(ok)
    d["tray_parts"] = trays
    with pytest.raises(InvalidMessage, match="tray_parts") as err:
        decode(json.dumps(d).encode())
    assert err.value.reason == "wrong_type"


@pytest.mark.parametrize("points, reason", [
    ([0.1, 0.2], "wrong_type"),  # not x, y, z triples
    ([0.0] * 3 * 17, "wrong_type"),  # more points than an arm has
    ([0.1, 0.2, 1e3], "out_of_range"),
    ("0.1,0.2,0.3", "wrong_type"),
])
def test_robot_state_arm_points_are_checked(points, reason):
    d = to_dict(RobotState(7, 8, (0.0,) * 7, (0.0,) * 7, (0.6, 0.0, 0.3), (0.0, 0.0, 0.0, 1.0),
                           0.03, "servo", "ok", 5, (0.0, 0.0, 0.36, 0.6, 0.0, 0.3)))
    d["arm_points"] = points
    with pytest.raises(InvalidMessage) as err:
        decode(json.dumps(d).encode())
    assert err.value.reason == reason


def test_a_restarted_publisher_is_accepted_when_its_stamp_is_newer():
    """A publisher killed and started again counts its seq from 1: with a newer stamp its
    samples are taken (and counted as a restart) even though no liveliness reset came;
    an old sample replayed (lower seq, older stamp) is still stale."""
    from dataclasses import replace

    inbox = Inbox(HandState)
    key = "gesturearm/t/perception/hand/right"
    last = replace(HAND, seq=555, stamp_ns=18_500_000_000)
    assert inbox.offer(key, encode(last)) == last
    replayed = replace(HAND, seq=300, stamp_ns=10_000_000_000)
    assert inbox.offer(key, encode(replayed)) is None
    fresh = replace(HAND, seq=1, stamp_ns=19_100_000_000)
    assert inbox.offer(key, encode(fresh)) == fresh
    assert inbox.offer(key, encode(replace(fresh, seq=2, stamp_ns=19_133_000_000))) is not None
    assert inbox.offer(key, encode(fresh)) is None  # a duplicate of the new stream
    assert inbox.restarts[key] == 1 and inbox.dropped["stale_seq"] == 2
