"""The fast codec against the reference (`bridge.messages`): on every valid example, every
invalid class and thousands of mutated payloads, both accept the same messages and refuse
the rest with the same reason."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bridge import codec
from bridge import messages as ref
from bridge.messages import InvalidMessage, RobotState, to_dict
from tests.bridge.test_messages import BAD, EXAMPLES

ARMS = [
    RobotState(20, 1, (0.1,) * 7, (0.0,) * 7, (0.6, 0.0, 0.3), (0.0, 1.0, 0.0, 0.0), 0.0, "follow", "ok",
               0, arm_points=(0.0, 0.0, 0.0, 0.1, 0.0, 0.4), tray_parts=(1, 0)),
]


def _outcome(decode, payload: bytes):
    try:
        return ("ok", decode(payload))
    except InvalidMessage as exc:
        return ("refused", exc.reason)


@pytest.mark.parametrize("msg", EXAMPLES + ARMS, ids=lambda m: m.TYPE)
def test_valid_messages_decode_to_the_same_message_and_encode_to_what_the_reference_reads(msg):
    payload = ref.encode(msg)
    assert codec.decode(payload) == msg == ref.decode(payload)
    assert ref.decode(codec.encode(msg)) == msg  # the unchecked encoder writes the same schema
    assert json.loads(codec.encode(msg)) == json.loads(payload)


@pytest.mark.parametrize("reason, payload", BAD, ids=[b[0] for b in BAD])
def test_every_invalid_class_is_refused_with_the_reference_reason(reason, payload):
    assert _outcome(codec.decode, payload) == ("refused", reason)


def test_the_wrong_type_for_a_key_is_refused():
    with pytest.raises(InvalidMessage, match="unexpected_type"):
        codec.decode(ref.encode(EXAMPLES[0]), RobotState)


_ODD_VALUES = [None, True, False, 0, -1, 1, 2, 7, 1.5, -0.5, 1e3, 1e6, 1e300, -1e300, 2 ** 64, "", "palm",
               "x" * 200, [], [0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0], [1, 0, 0, 0], [0.5] * 7,
               [0] * 2, [1, 1], [True, 0], {}, {"idle": 0.5}, {"idle": 2.0}, {"nope": 0.1}, [[1, 2, 3]]]


def test_thousands_of_mutated_payloads_get_the_same_verdict():
    """Every field of every example set to odd values, dropped, duplicated under an unknown
    name, and random mixes of those: the same message or the same reason, every time."""
    rng = np.random.default_rng(0)
    cases = []
    for msg in EXAMPLES + ARMS:
        d = to_dict(msg)
        for k in d:
            for v in _ODD_VALUES:
                cases.append({**d, k: v})
            cases.append({kk: vv for kk, vv in d.items() if kk != k})
            cases.append({**d, k + "_x": d[k]})
        for _ in range(300):
            c = dict(d)
            for k in rng.choice(list(d), size=rng.integers(1, 4), replace=False):
                c[k] = _ODD_VALUES[rng.integers(len(_ODD_VALUES))]
            keys = list(c)
            rng.shuffle(keys)  # the envelope need not come first
            cases.append({k: c[k] for k in keys})
    agree, accepted = 0, 0
    for c in cases:
        payload = json.dumps(c).encode()
        a, b = _outcome(codec.decode, payload), _outcome(ref.decode, payload)
        assert a == b, (c, a, b)
        agree += 1
        accepted += a[0] == "ok"
    assert agree > 5000 and accepted > 100  # both verdicts are exercised


def test_non_finite_and_malformed_json_are_refused_like_the_reference():
    good = json.dumps(to_dict(EXAMPLES[0]))
    for payload in (good.replace("0.9", "NaN", 1), good.replace("0.9", "1e999", 1),
                    good.replace("0.9", "Infinity", 1), good[:-3], good + "x", "null", '"HandState"'):
        assert _outcome(codec.decode, payload.encode()) == _outcome(ref.decode, payload.encode())


def test_a_quaternion_off_the_unit_sphere_by_more_than_the_tolerance_is_refused():
    tol = ref.QUAT_NORM_TOL
    for scale, ok in ((1 + 0.9 * tol, True), (1 - 0.9 * tol, True), (1 + 1.1 * tol, False),
                      (1 - 1.1 * tol, False)):
        d = to_dict(EXAMPLES[0])
        q = np.array(d["orientation"]) * scale
        d["orientation"] = q.tolist()
        assert math.isclose(float(np.linalg.norm(q)), scale)
        verdict = _outcome(codec.decode, json.dumps(d).encode())
        assert (verdict[0] == "ok") == ok and verdict == _outcome(ref.decode, json.dumps(d).encode())
