"""The fast wire codec: the same messages and the same rules as `bridge.messages`, in C.

`decode` validates a payload with msgspec (structs with the schema's constraints: types,
ranges, label vocabularies, vector lengths, string lengths, no unknown fields), runs
the few checks msgspec cannot state (unit quaternions and rays, flat point triples,
tray lists) and builds the message; about 3 us instead of 11 for a HandState. Whatever
the fast path refuses goes through `bridge.messages.decode`, the reference, which
accepts or refuses it with the reason and the field named, so a refused payload gets
exactly the reference's reason; and the fast path accepts nothing the reference
refuses (`tests/bridge/test_codec.py` checks both on valid, invalid and random payloads).

`encode` writes a message without checking it again: for a node's own messages, which
its code built (a receiver validates everything it takes in). `bridge.messages.encode`
is the checked one.
"""

from __future__ import annotations

import math
import operator
from dataclasses import fields
from typing import Annotated, Literal, Union

import msgspec
from msgspec import Meta

from bridge import messages as m
from bridge.messages import InvalidMessage, Message

_Stamp = Annotated[int, Meta(ge=0, le=2**63 - 1)]  # larger ones: the reference decides
_Text = Annotated[str, Meta(max_length=128)]
_Unit = Annotated[float, Meta(ge=0.0, le=1.0)]
_Pos = Annotated[float, Meta(ge=-m.MAX_ABS_POSITION_M, le=m.MAX_ABS_POSITION_M)]
_QuatPart = Annotated[float, Meta(ge=-(1.0 + m.QUAT_NORM_TOL), le=1.0 + m.QUAT_NORM_TOL)]
_Angle = Annotated[float, Meta(ge=-2 * math.pi, le=2 * math.pi)]
_Rate = Annotated[float, Meta(ge=-20.0, le=20.0)]
_Vec3 = tuple[_Pos, _Pos, _Pos]
_Quat = tuple[_QuatPart, _QuatPart, _QuatPart, _QuatPart]
_Joints = tuple[_Angle, _Angle, _Angle, _Angle, _Angle, _Angle, _Angle]
_JointRates = tuple[_Rate, _Rate, _Rate, _Rate, _Rate, _Rate, _Rate]


def _labels(values: tuple[str, ...]):
    return Literal[values]  # type: ignore[valid-type]


class _Wire(msgspec.Struct, tag_field="type", forbid_unknown_fields=True, frozen=True):
    v: Literal[1]


class _HandState(_Wire, tag="HandState"):
    stamp_ns: _Stamp
    seq: _Stamp
    side: _labels(m.SIDES)
    detected: bool
    centre: _Vec3
    orientation: _Quat
    posture: _labels(m.POSTURES)
    posture_confidence: _Unit
    tracking_confidence: _Unit
    frame_id: _Text


class _GestureState(_Wire, tag="GestureState"):
    stamp_ns: _Stamp
    seq: _Stamp
    side: _labels(m.SIDES)
    state: _labels(m.GESTURE_STATES)
    scores: dict[_labels(m.GESTURE_STATES), _Unit]
    ray_origin: _Vec3 | None
    ray_direction: tuple[_QuatPart, _QuatPart, _QuatPart] | None


class _AssemblyStep(_Wire, tag="AssemblyStep"):
    stamp_ns: _Stamp
    seq: _Stamp
    gesture: _labels(m.ASSEMBLY_GESTURES)
    step_index: _Stamp
    confidence: _Unit
    progress: _Unit
    event: _labels(m.STEP_EVENTS)


class _RobotState(_Wire, tag="RobotState"):
    stamp_ns: _Stamp
    seq: _Stamp
    q: _Joints
    dq: _JointRates
    tcp_position: _Vec3
    tcp_orientation: _Quat
    gripper: Annotated[float, Meta(ge=0.0, le=0.2)]
    mode: _labels(m.ROBOT_MODES)
    status: _Text
    perception_stamp_ns: _Stamp
    arm_points: Annotated[tuple[_Pos, ...], Meta(max_length=3 * m.MAX_ARM_POINTS)]
    tray_parts: Annotated[tuple[Literal[0, 1], ...], Meta(max_length=len(m.TRAY_SLOTS))]


class _RobotCommand(_Wire, tag="RobotCommand"):
    stamp_ns: _Stamp
    seq: _Stamp
    command: _labels(m.COMMANDS)
    source: _Text


class _CellState(_Wire, tag="CellState"):
    stamp_ns: _Stamp
    seq: _Stamp
    state: _labels(m.CELL_STATES)
    previous: _labels(m.CELL_STATES)
    why: _Text
    policy: _labels(m.CELL_POLICIES)
    step_index: Annotated[int, Meta(ge=0, lt=len(m.ASSEMBLY_TASK))]
    cycle: _Stamp
    event: bool
    reaction: _Text
    job: _Text


_STRUCTS = (_HandState, _GestureState, _AssemblyStep, _RobotState, _RobotCommand, _CellState)
_DECODER = msgspec.json.Decoder(Union[_STRUCTS])  # noqa: UP007 - a tuple of types
_CLASS = {s: m.MESSAGE_TYPES[s.__struct_config__.tag] for s in _STRUCTS}
_FIELDS = {s: tuple(f for f in s.__struct_fields__ if f != "v") for s in _STRUCTS}
for _s in _STRUCTS:  # the messages are built positionally from the structs
    assert _FIELDS[_s] == tuple(f.name for f in fields(_CLASS[_s])), _s
_GET = {s: operator.attrgetter(*_FIELDS[s]) for s in _STRUCTS}


def _plain(obj):
    """Numpy scalars and arrays (messages are often built from them) as plain numbers."""
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise NotImplementedError(f"{type(obj).__name__} is not part of any message")


_ENCODER = msgspec.json.Encoder(enc_hook=_plain)
_PREFIX = {cls: b'{"v":%d,"type":"%s",' % (m.SCHEMA_VERSION, cls.TYPE.encode())
           for cls in m.MESSAGE_TYPES.values()}


_LO, _HI = (1.0 - m.QUAT_NORM_TOL) ** 2, (1.0 + m.QUAT_NORM_TOL) ** 2  # |norm - 1| <= tol


def _unit(v: tuple[float, ...]) -> bool:
    s = 0.0
    for x in v:
        s += x * x
    return _LO <= s <= _HI


def _semantic_ok(w) -> bool:
    """The checks msgspec's constraints cannot state (False: ask the reference)."""
    t = type(w)
    if t is _HandState:
        return _unit(w.orientation)
    if t is _RobotState:
        return _unit(w.tcp_orientation) and len(w.arm_points) % 3 == 0 and \
            len(w.tray_parts) in (0, len(m.TRAY_SLOTS))
    if t is _GestureState:
        if w.ray_origin is None and w.ray_direction is None:
            return True
        return w.ray_origin is not None and w.ray_direction is not None and _unit(w.ray_direction)
    return True


def decode(payload: bytes, expected: type | None = None) -> Message:
    """Parse and validate one payload (as `bridge.messages.decode`, faster)."""
    if len(payload) <= m.MAX_PAYLOAD_BYTES:
        try:
            w = _DECODER.decode(payload)
        except (msgspec.ValidationError, msgspec.DecodeError):
            w = None
        if w is not None and _semantic_ok(w):
            cls = _CLASS[type(w)]
            if expected is not None and cls is not expected:
                raise InvalidMessage("unexpected_type", f"got {cls.TYPE}, this key carries "
                                                        f"{expected.__name__}")
            # the frozen dataclass filled directly: its __init__ costs twice the whole decode
            msg = object.__new__(cls)
            msg.__dict__.update(zip(_FIELDS[type(w)], _GET[type(w)](w)))
            return msg
    return m.decode(payload, expected)  # refuses it, naming the reason (or, rarely, accepts)


def encode(msg: Message) -> bytes:
    """Compact JSON of one of this node's own messages, not checked again."""
    return _PREFIX[type(msg)] + _ENCODER.encode(msg)[1:]
