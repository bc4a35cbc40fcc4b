"""gesturearm's messages as protobuf (`gesturearm.proto`, package `gesturearm.v1`).

`to_protobuf(msg)` encodes any wire message; `from_protobuf(type_name, data)` decodes one
and validates it with the same rules as the JSON wire (`bridge.messages.from_dict`), so a
plant system's bad message is refused with the same reasons. The schema is loaded from
`gesturearm.pb`, the descriptor set protoc made of the .proto (data, no generated code).
"""

from __future__ import annotations

from dataclasses import fields
from functools import cache
from importlib import resources

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.message import DecodeError

from bridge.messages import MESSAGE_TYPES, SCHEMA_VERSION, InvalidMessage, Message, from_dict

PACKAGE = "gesturearm.v1"
OPTIONAL_VECTORS = {"ray_origin", "ray_direction"}  # empty on the wire = None in the message


def descriptor_set() -> bytes:
    """The FileDescriptorSet of gesturearm.proto (what a schema registry or MCAP takes)."""
    return (resources.files("bridge.proto") / "gesturearm.pb").read_bytes()


@cache
def _pool() -> descriptor_pool.DescriptorPool:
    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(descriptor_set()).file:
        pool.Add(fd)
    return pool


@cache
def message_class(type_name: str):
    """The protobuf message class of a wire type ("HandState", ...)."""
    if type_name not in MESSAGE_TYPES:
        raise InvalidMessage("unknown_type", f"type {type_name!r}; known: {', '.join(MESSAGE_TYPES)}")
    return message_factory.GetMessageClass(_pool().FindMessageTypeByName(f"{PACKAGE}.{type_name}"))


def to_protobuf(msg: Message) -> bytes:
    """The message as protobuf bytes (its fields one to one, `v` = the schema version)."""
    pb = message_class(msg.TYPE)(v=SCHEMA_VERSION)
    for f in fields(type(msg)):
        value = getattr(msg, f.name)
        if value is None:
            continue
        if isinstance(value, dict):
            getattr(pb, f.name).update({k: float(x) for k, x in value.items()})
        elif isinstance(value, tuple):
            getattr(pb, f.name).extend(value)
        else:
            setattr(pb, f.name, value)
    return pb.SerializeToString()


def from_protobuf(type_name: str, data: bytes) -> Message:
    """Decode and validate protobuf bytes of `type_name`; raises InvalidMessage with a reason."""
    cls = message_class(type_name)
    try:
        pb = cls.FromString(data)
    except DecodeError as exc:
        raise InvalidMessage("not_protobuf", f"{type_name}: {exc}") from exc
    d: dict = {"v": pb.v, "type": type_name}
    for f in fields(MESSAGE_TYPES[type_name]):
        value = getattr(pb, f.name)
        if hasattr(value, "items"):
            d[f.name] = dict(value.items())
        elif hasattr(value, "extend"):
            d[f.name] = list(value) if len(value) or f.name not in OPTIONAL_VECTORS else None
        else:
            d[f.name] = value
    return from_dict(d)


__all__ = ["PACKAGE", "descriptor_set", "from_protobuf", "message_class", "to_protobuf"]
