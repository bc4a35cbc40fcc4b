"""JSON Schema (draft 2020-12) of each wire message, for MCAP files and Foxglove.

Built from the message dataclasses, so it cannot drift from the code: every
field is required, tuples are fixed-length arrays of numbers, the enumerated
strings list their choices.
"""

from __future__ import annotations

import typing
from dataclasses import fields
from typing import Any

from bridge import messages as m

_CHOICES = {
    ("HandState", "side"): m.SIDES, ("HandState", "posture"): m.POSTURES,
    ("GestureState", "side"): m.SIDES, ("GestureState", "state"): m.GESTURE_STATES,
    ("AssemblyStep", "gesture"): m.ASSEMBLY_GESTURES, ("AssemblyStep", "event"): m.STEP_EVENTS,
    ("RobotState", "mode"): m.ROBOT_MODES,
    ("RobotCommand", "command"): m.COMMANDS, ("CellState", "state"): m.CELL_STATES,
    ("CellState", "previous"): m.CELL_STATES, ("CellState", "policy"): m.CELL_POLICIES,
}


def _type_schema(tp: Any) -> dict[str, Any]:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is bool:
        return {"type": "boolean"}
    if tp is int:
        return {"type": "integer", "minimum": 0}
    if tp is float:
        return {"type": "number"}
    if tp is str:
        return {"type": "string"}
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return {"type": "array", "items": {"type": "number"}}
        return {"type": "array", "items": {"type": "number"}, "minItems": len(args),
                "maxItems": len(args)}
    if origin is dict:
        return {"type": "object", "additionalProperties": {"type": "number"}}
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        inner = [a for a in args if a is not type(None)]
        return {"anyOf": [_type_schema(inner[0]), {"type": "null"}]}
    raise TypeError(f"no JSON schema for {tp!r}")  # pragma: no cover - a new field type


def schema_for(cls: type) -> dict[str, Any]:
    """The JSON Schema of one message class, envelope included."""
    hints = typing.get_type_hints(cls)
    props: dict[str, Any] = {
        "v": {"const": m.SCHEMA_VERSION, "description": "schema version"},
        "type": {"const": cls.TYPE},
    }
    required = ["v", "type"]
    for f in fields(cls):
        s = _type_schema(hints[f.name])
        choices = _CHOICES.get((cls.TYPE, f.name))
        if choices:
            s["enum"] = list(choices)
        props[f.name] = s
        required.append(f.name)  # the encoder always writes every field
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": cls.TYPE, "type": "object", "properties": props, "required": required,
        "additionalProperties": False,
    }


LIVELINESS_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "Liveliness", "type": "object",
    "properties": {"node": {"type": "string"}, "alive": {"type": "boolean"}},
    "required": ["node", "alive"], "additionalProperties": False,
}
