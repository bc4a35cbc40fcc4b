"""The wire schema: one versioned, typed JSON message per topic, validated on receipt.

Every message is a frozen dataclass with a `TYPE` tag. `encode` writes
`{"v": SCHEMA_VERSION, "type": TYPE, ...fields}` as compact UTF-8 JSON;
`decode` checks the envelope and every field (type, finiteness, ranges, unit
quaternions) and raises `InvalidMessage` with a short machine-readable
`reason` and a human message naming the field. Units: metres, radians,
seconds, stamps in integer nanoseconds; quaternions (x, y, z, w).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

import orjson

from bridge.errors import GesturearmError

SCHEMA_VERSION = 1
TRAY_SLOTS = ("right", "left")  # the handover trays, in the order RobotState lists them
MAX_PAYLOAD_BYTES = 64 * 1024
MAX_ABS_POSITION_M = 20.0  # a sane range for any position in the world frame
QUAT_NORM_TOL = 1e-3
MAX_ARM_POINTS = 16

SIDES = ("left", "right")
POSTURES = ("palm", "fist", "unknown")
GESTURE_STATES = ("idle", "preparation", "pointing", "hello", "retraction")
ASSEMBLY_GESTURES = ("none", "G1", "G2", "G3", "G4", "G5")
ASSEMBLY_STEPS = ASSEMBLY_GESTURES[1:]  # the five gestures a task is made of ("none" is no step)
# the recogniser's verdict on a gesture that just ended ("" on every other frame)
STEP_EVENTS = ("", "step_done", "skipped", "out_of_order", "repeated", "rejected", "uncertain",
               "no_take")
# the motor-hose task both sides follow: take in the right claw, in the left, join, screw,
# take again, join, screw, put in the box (AssemblyStep.step_index indexes it)
ASSEMBLY_TASK = ("G1", "G2", "G3", "G4", "G1", "G3", "G4", "G5")
ROBOT_MODES = ("hold", "servo", "move", "follow", "home", "stop")
# an operator's commands: stop latches (no motion, no engaging) until resume, and then a
# fresh engaging palm; hold lets go of the clutch and holds; home goes home
COMMANDS = ("follow", "hold", "home", "stop", "resume")
CELL_STATES = ("idle", "fetching", "paused")
CELL_POLICIES = ("anticipative", "reactive")


class InvalidMessage(GesturearmError):
    """A received payload that does not fit the schema; `reason` is a short drop category."""

    def __init__(self, reason: str, detail: str):
        self.reason = reason
        super().__init__(f"{reason}: {detail}")


def _fail(reason: str, detail: str):
    raise InvalidMessage(reason, detail)


# -- field checks ----------------------------------------------------------------------------
def _int(d: dict, name: str, lo: int = 0) -> int:
    v = d[name]
    if not isinstance(v, int) or isinstance(v, bool):
        _fail("wrong_type", f"'{name}' must be an integer, got {type(v).__name__}")
    if v < lo:
        _fail("out_of_range", f"'{name}' must be >= {lo}, got {v}")
    return v


def _float(d: dict, name: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    v = d[name]
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        _fail("wrong_type", f"'{name}' must be a number, got {type(v).__name__}")
    v = float(v)
    if not math.isfinite(v):
        _fail("not_finite", f"'{name}' is {v}")
    if not lo <= v <= hi:
        _fail("out_of_range", f"'{name}' must be in [{lo}, {hi}], got {v}")
    return v


def _bool(d: dict, name: str) -> bool:
    v = d[name]
    if not isinstance(v, bool):
        _fail("wrong_type", f"'{name}' must be true or false, got {type(v).__name__}")
    return v


def _str(d: dict, name: str, choices: tuple[str, ...] | None = None, max_len: int = 128) -> str:
    v = d[name]
    if not isinstance(v, str):
        _fail("wrong_type", f"'{name}' must be a string, got {type(v).__name__}")
    if choices is not None and v not in choices:
        _fail("out_of_range", f"'{name}' must be one of {', '.join(choices)}; got '{v[:40]}'")
    if len(v) > max_len:
        _fail("out_of_range", f"'{name}' is longer than {max_len} characters")
    return v


_NON_FINITE = re.compile(rb"(?<![A-Za-z\"])(-?Infinity|NaN)(?![A-Za-z\"])|\d[eE]\+?\d{3,}")
_NUMBER_TYPES = frozenset((int, float))


def _vec(d: dict, name: str, n: int, bound: float = math.inf) -> tuple[float, ...]:
    v = d[name]
    if not isinstance(v, (list, tuple)) or len(v) != n:
        _fail("wrong_type", f"'{name}' must be a list of {n} numbers")
    # fast path (C-level loops): all plain numbers, finite, within the bound
    if set(map(type, v)) <= _NUMBER_TYPES:
        out = tuple(map(float, v))
        if all(map(math.isfinite, out)) and max(map(abs, out), default=0.0) <= bound:
            return out
    out = []
    for i, item in enumerate(v):  # slow path (e.g. numpy scalars): name the first bad element
        if not isinstance(item, (int, float)) or isinstance(item, bool):
            _fail("wrong_type", f"'{name}[{i}]' must be a number, got {type(item).__name__}")
        x = float(item)
        if not math.isfinite(x):
            _fail("not_finite", f"'{name}[{i}]' is {x}")
        if abs(x) > bound:
            _fail("out_of_range", f"'{name}[{i}]' = {x} is beyond +-{bound}")
        out.append(x)
    return tuple(out)


def _quat(d: dict, name: str) -> tuple[float, float, float, float]:
    q = _vec(d, name, 4, 1.0 + QUAT_NORM_TOL)
    norm = math.sqrt(sum(x * x for x in q))
    if abs(norm - 1.0) > QUAT_NORM_TOL:
        _fail("bad_quaternion", f"'{name}' has norm {norm:.6f}, expected 1 within {QUAT_NORM_TOL}")
    return q  # type: ignore[return-value]


def _scores(d: dict, name: str, keys: tuple[str, ...]) -> dict[str, float]:
    v = d[name]
    if not isinstance(v, dict) or set(v) - set(keys):
        _fail("wrong_type", f"'{name}' must map some of {', '.join(keys)} to numbers")
    return {k: _float(v, k, 0.0, 1.0) for k in v}


# -- messages --------------------------------------------------------------------------------
@dataclass(frozen=True)
class HandState:
    """One hand seen in one depth frame (world frame unless `frame_id` says otherwise)."""

    TYPE: ClassVar[str] = "HandState"
    stamp_ns: int
    seq: int
    side: str
    detected: bool
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [m]
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)  # x, y, z, w
    posture: str = "unknown"
    posture_confidence: float = 0.0
    tracking_confidence: float = 0.0
    frame_id: str = "world"

    @classmethod
    def _check(cls, d: dict) -> dict:
        return dict(
            stamp_ns=_int(d, "stamp_ns"), seq=_int(d, "seq"), side=_str(d, "side", SIDES),
            detected=_bool(d, "detected"), centre=_vec(d, "centre", 3, MAX_ABS_POSITION_M),
            orientation=_quat(d, "orientation"), posture=_str(d, "posture", POSTURES),
            posture_confidence=_float(d, "posture_confidence", 0.0, 1.0),
            tracking_confidence=_float(d, "tracking_confidence", 0.0, 1.0),
            frame_id=_str(d, "frame_id"),
        )


@dataclass(frozen=True)
class GestureState:
    """The dynamic gesture state of one arm; `ray_*` only when pointing."""

    TYPE: ClassVar[str] = "GestureState"
    stamp_ns: int
    seq: int
    side: str
    state: str
    scores: dict[str, float] = field(default_factory=dict)
    ray_origin: tuple[float, float, float] | None = None  # [m] world
    ray_direction: tuple[float, float, float] | None = None  # unit vector, world

    @classmethod
    def _check(cls, d: dict) -> dict:
        out = dict(
            stamp_ns=_int(d, "stamp_ns"), seq=_int(d, "seq"), side=_str(d, "side", SIDES),
            state=_str(d, "state", GESTURE_STATES),
            scores=_scores(d, "scores", GESTURE_STATES),
            ray_origin=None, ray_direction=None,
        )
        if d.get("ray_origin") is not None or d.get("ray_direction") is not None:
            out["ray_origin"] = _vec(d, "ray_origin", 3, MAX_ABS_POSITION_M)
            direction = _vec(d, "ray_direction", 3, 1.0 + QUAT_NORM_TOL)
            norm = math.sqrt(sum(x * x for x in direction))
            if abs(norm - 1.0) > QUAT_NORM_TOL:
                _fail("out_of_range", f"'ray_direction' has norm {norm:.6f}, expected 1")
            out["ray_direction"] = direction
        return out


@dataclass(frozen=True)
class AssemblyStep:
    """The recognised assembly gesture and where the operator is in the task."""

    TYPE: ClassVar[str] = "AssemblyStep"
    stamp_ns: int
    seq: int
    gesture: str
    step_index: int
    confidence: float
    progress: float = 0.0  # [0, 1] how far the current gesture has gone
    event: str = ""  # STEP_EVENTS: what the recogniser made of a gesture that just ended

    @classmethod
    def _check(cls, d: dict) -> dict:
        return dict(
            stamp_ns=_int(d, "stamp_ns"), seq=_int(d, "seq"),
            gesture=_str(d, "gesture", ASSEMBLY_GESTURES), step_index=_int(d, "step_index"),
            confidence=_float(d, "confidence", 0.0, 1.0), progress=_float(d, "progress", 0.0, 1.0),
            event=_str(d, "event", STEP_EVENTS),
        )


@dataclass(frozen=True)
class RobotState:
    """What the controller commands and why."""

    TYPE: ClassVar[str] = "RobotState"
    stamp_ns: int
    seq: int
    q: tuple[float, ...]  # [rad] 7 joints
    dq: tuple[float, ...]  # [rad/s]
    tcp_position: tuple[float, float, float]  # [m] world
    tcp_orientation: tuple[float, float, float, float]  # x, y, z, w
    gripper: float  # [m] per finger
    mode: str
    status: str
    perception_stamp_ns: int = 0  # newest perception stamp used (0: none)
    # [m] world x, y, z of points along the arm (base to TCP), flat; lets a camera that sees
    # the robot leave it out of the operator's body (robot self-filtering)
    arm_points: tuple[float, ...] = ()
    # the handover trays' presence sensors, in TRAY_SLOTS order: 1 a part lies on it, 0 none;
    # () a robot without trays. Tells the top view's recogniser whether a take took a part
    tray_parts: tuple[int, ...] = ()

    @classmethod
    def _check(cls, d: dict) -> dict:
        pts = d["arm_points"]
        if not isinstance(pts, (list, tuple)) or len(pts) % 3 or len(pts) > 3 * MAX_ARM_POINTS:
            _fail("wrong_type", f"'arm_points' must be a flat list of x, y, z triples "
                                f"(at most {MAX_ARM_POINTS} points)")
        trays = d["tray_parts"]
        if not isinstance(trays, (list, tuple)) or len(trays) not in (0, len(TRAY_SLOTS)) or \
                any(type(v) is not int or v not in (0, 1) for v in trays):
            _fail("wrong_type", f"'tray_parts' must be [] or {len(TRAY_SLOTS)} values 0 or 1 "
                                f"(trays {', '.join(TRAY_SLOTS)}), got {trays!r}")
        return dict(
            tray_parts=tuple(trays),
            arm_points=_vec(d, "arm_points", len(pts), MAX_ABS_POSITION_M),
            stamp_ns=_int(d, "stamp_ns"), seq=_int(d, "seq"), q=_vec(d, "q", 7, 2 * math.pi),
            dq=_vec(d, "dq", 7, 20.0), tcp_position=_vec(d, "tcp_position", 3, MAX_ABS_POSITION_M),
            tcp_orientation=_quat(d, "tcp_orientation"), gripper=_float(d, "gripper", 0.0, 0.2),
            mode=_str(d, "mode", ROBOT_MODES), status=_str(d, "status"),
            perception_stamp_ns=_int(d, "perception_stamp_ns"),
        )


@dataclass(frozen=True)
class RobotCommand:
    """A mode change from a UI or a script."""

    TYPE: ClassVar[str] = "RobotCommand"
    stamp_ns: int
    seq: int
    command: str
    source: str = "cli"

    @classmethod
    def _check(cls, d: dict) -> dict:
        return dict(
            stamp_ns=_int(d, "stamp_ns"), seq=_int(d, "seq"),
            command=_str(d, "command", COMMANDS), source=_str(d, "source"),
        )


@dataclass(frozen=True)
class CellState:
    """The assembly cell's state machine after a transition or an unusual event."""

    TYPE: ClassVar[str] = "CellState"
    stamp_ns: int
    seq: int
    state: str  # CELL_STATES
    previous: str  # the state before (equal to `state` for an event)
    why: str  # the transition's cause, or the event's name
    policy: str  # CELL_POLICIES
    step_index: int  # the expected step of the task (ASSEMBLY_TASK)
    cycle: int
    event: bool = False  # an unusual event (then `reaction` says what the cell does about it)
    reaction: str = ""
    job: str = ""  # the fetch under way, "component->slot", or ""

    @classmethod
    def _check(cls, d: dict) -> dict:
        step = _int(d, "step_index")
        if step >= len(ASSEMBLY_TASK):
            _fail("out_of_range", f"'step_index' must be < {len(ASSEMBLY_TASK)}, got {step}")
        return dict(
            stamp_ns=_int(d, "stamp_ns"), seq=_int(d, "seq"), state=_str(d, "state", CELL_STATES),
            previous=_str(d, "previous", CELL_STATES), why=_str(d, "why"),
            policy=_str(d, "policy", CELL_POLICIES), step_index=step, cycle=_int(d, "cycle"),
            event=_bool(d, "event"), reaction=_str(d, "reaction"), job=_str(d, "job"),
        )


MESSAGE_TYPES: dict[str, type] = {
    cls.TYPE: cls for cls in (HandState, GestureState, AssemblyStep, RobotState, RobotCommand,
                              CellState)
}
Message = HandState | GestureState | AssemblyStep | RobotState | RobotCommand | CellState


_FIELD_NAMES: dict[type, tuple[str, ...]] = {
    cls: tuple(f.name for f in fields(cls)) for cls in MESSAGE_TYPES.values()
}
_ALLOWED_KEYS: dict[type, frozenset[str]] = {
    cls: frozenset(names) | {"v", "type"} for cls, names in _FIELD_NAMES.items()
}


def to_dict(msg: Message) -> dict[str, Any]:
    """The message as a JSON-ready dict with the envelope (tuples become lists)."""
    d: dict[str, Any] = {"v": SCHEMA_VERSION, "type": msg.TYPE}
    for name in _FIELD_NAMES[type(msg)]:
        v = getattr(msg, name)
        d[name] = list(v) if isinstance(v, tuple) else (dict(v) if isinstance(v, dict) else v)
    return d


def encode(msg: Message) -> bytes:
    """Compact UTF-8 JSON bytes; raises InvalidMessage if the message itself is invalid.

    The sender runs the same field checks as the receiver (on the dict, without a
    JSON round trip), so a node never puts a message its peers would drop.
    """
    try:
        body = type(msg)._check(to_dict(msg))  # checked and normalised (plain floats)
    except KeyError as exc:  # pragma: no cover - dataclass fields are always present
        _fail("missing_field", f"{msg.TYPE} needs field {exc.args[0]!r}")
    try:
        # compact; the checks above already refused NaN/inf
        return orjson.dumps({"v": SCHEMA_VERSION, "type": msg.TYPE, **body})
    except (TypeError, orjson.JSONEncodeError) as exc:
        _fail("wrong_type", f"{msg.TYPE} is not JSON-serialisable: {exc}")
        raise  # unreachable


def from_dict(d: Any) -> Message:
    """Validate a decoded JSON object and build its message."""
    if not isinstance(d, dict):
        _fail("not_an_object", f"payload is a JSON {type(d).__name__}, expected an object")
    if d.get("v") != SCHEMA_VERSION:
        _fail("unknown_version", f"schema version {d.get('v')!r}, this build reads {SCHEMA_VERSION}")
    tag = d.get("type")
    cls = MESSAGE_TYPES.get(tag) if isinstance(tag, str) else None
    if cls is None:
        _fail("unknown_type", f"type {d.get('type')!r}; known: {', '.join(MESSAGE_TYPES)}")
    extra = d.keys() - _ALLOWED_KEYS[cls]
    if extra:
        _fail("unknown_field", f"{cls.TYPE} has no field(s) {', '.join(sorted(extra))}")
    try:
        return cls(**cls._check(d))
    except KeyError as exc:
        _fail("missing_field", f"{cls.TYPE} needs field {exc.args[0]!r}")
        raise  # unreachable; keeps type checkers calm


def decode(payload: bytes, expected: type | None = None) -> Message:
    """Parse and validate one payload; raises InvalidMessage with a drop reason."""
    if len(payload) > MAX_PAYLOAD_BYTES:
        _fail("oversized", f"{len(payload)} bytes > {MAX_PAYLOAD_BYTES}")
    try:
        d = orjson.loads(payload)
    except (orjson.JSONDecodeError, RecursionError) as exc:
        if _NON_FINITE.search(payload):  # Python's json.dumps writes these by default
            _fail("not_finite", "payload holds NaN or Infinity (not valid JSON)")
        _fail("not_json", str(exc)[:80])
    msg = from_dict(d)
    if expected is not None and not isinstance(msg, expected):
        _fail("unexpected_type", f"got {msg.TYPE}, this key carries {expected.__name__}")
    return msg
