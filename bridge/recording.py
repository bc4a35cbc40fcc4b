"""MCAP record and replay of everything under `gesturearm/<cell>/**`, and `echo`.

The recorder writes each sample as it arrived (payload bytes unchanged, log
time = receive time in ns) on a channel per key, with the message's JSON
Schema (`encoding="jsonschema"`, `message_encoding="json"`), so Foxglove
opens the file. Payloads that do not decode are kept too, on a schemaless
channel of their own, `<key>/_invalid` (encoding `x-gesturearm-invalid`), and
counted: nothing received is lost, and no topic mixes two encodings. Liveliness
changes of the cell's nodes go to `gesturearm/<cell>/alive/<node>` as
`Liveliness` records. Foxglove's well-known schemas (`view`: images, 3D scenes,
transforms of `bridge.foxglove.views`) go beside them, protobuf-encoded with the
SDK's own schemas, on topics of their own.

The replayer publishes the payloads again on their keys (an invalid one on
the key it came on; the Foxglove views are left out: they are drawn from the
messages) with the original spacing (`rate=1.0`), scaled (`rate=2.0` is twice
as fast) or as fast as possible (`rate=None`), and re-declares the recorded liveliness tokens, so a
controller sees a perception node appear and die as it did live.
"""

from __future__ import annotations

import json
import threading
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from bridge.codec import decode
from bridge.errors import GesturearmError
from bridge.jsonschema import LIVELINESS_SCHEMA, schema_for
from bridge.messages import MESSAGE_TYPES, InvalidMessage
from bridge.transport import Node

INVALID_CHANNEL_ENCODING = "x-gesturearm-invalid"
INVALID_SUFFIX = "/_invalid"
VIEW_PREFIX = "foxglove."  # schema names of the views


class RecordingError(GesturearmError):
    """A recording could not be read or written."""


@dataclass(frozen=True)
class Record:
    """One recorded sample."""

    key: str
    log_time_ns: int
    payload: bytes
    schema: str  # message type, "Liveliness", a "foxglove.*" view, or "" for a payload that did not decode


class Recorder:
    """Thread-safe MCAP writer fed by Zenoh callbacks; use as a context manager."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise RecordingError(f"cannot write {self.path}: {exc}") from exc
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="gesturearm")
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str], int] = {}
        self._seq: Counter[int] = Counter()
        self._lock = threading.Lock()
        self.counts: Counter[str] = Counter()
        self._closed = False

    def _schema_id(self, name: str) -> int:
        sid = self._schemas.get(name)
        if sid is None:
            if name == "":
                sid = 0
            else:
                body = LIVELINESS_SCHEMA if name == "Liveliness" else schema_for(MESSAGE_TYPES[name])
                sid = self._writer.register_schema(name=name, encoding="jsonschema",
                                                   data=json.dumps(body).encode())
            self._schemas[name] = sid
        return sid

    def _channel(self, key: str, schema: str) -> int:
        ch = self._channels.get((key, schema))
        if ch is None:
            ch = self._writer.register_channel(
                topic=key if schema else key + INVALID_SUFFIX,
                message_encoding="json" if schema else INVALID_CHANNEL_ENCODING,
                schema_id=self._schema_id(schema),
            )
            self._channels[(key, schema)] = ch
        return ch

    def _view_channel(self, topic: str, schema) -> int:
        ch = self._channels.get((topic, schema.name))
        if ch is None:
            if schema.name not in self._schemas:
                self._schemas[schema.name] = self._writer.register_schema(
                    name=schema.name, encoding=schema.encoding, data=bytes(schema.data))
            ch = self._writer.register_channel(topic=topic, message_encoding="protobuf",
                                               schema_id=self._schemas[schema.name])
            self._channels[(topic, schema.name)] = ch
        return ch

    def _add(self, ch: int, data: bytes, log_time_ns: int) -> None:
        """One message on channel `ch` (the lock held)."""
        self._seq[ch] += 1
        self._writer.add_message(channel_id=ch, log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns, sequence=self._seq[ch])

    def view(self, topic: str, msg, log_time_ns: int) -> None:
        """Record a Foxglove message (`foxglove.messages.*`) on `topic`, protobuf-encoded."""
        schema = msg.get_schema()
        data = msg.encode()
        with self._lock:
            if self._closed:
                return
            self._add(self._view_channel(topic, schema), data, log_time_ns)
            self.counts["view"] += 1

    def message(self, key: str, payload: bytes, type_name: str, log_time_ns: int) -> None:
        """Record one of the cell's messages whose type is known (no decoding again)."""
        self._write(key, payload, log_time_ns, type_name)

    def invalid(self, key: str, payload: bytes, log_time_ns: int) -> None:
        """Record a payload received on `key` that did not decode (on `<key>/_invalid`)."""
        self._write(key, payload, log_time_ns, "")

    def write(self, key: str, payload: bytes, log_time_ns: int) -> None:
        """Record one sample (any bytes); its schema is the message type it decodes to."""
        try:
            schema = decode(payload).TYPE
        except InvalidMessage:
            schema = ""
        self._write(key, payload, log_time_ns, schema)

    def write_liveliness(self, key: str, node: str, alive: bool, log_time_ns: int) -> None:
        """Record a liveliness change of `node` (its token key is `key`)."""
        self._write(key, json.dumps({"node": node, "alive": alive}).encode(), log_time_ns,
                    "Liveliness")

    def _write(self, key: str, payload: bytes, log_time_ns: int, schema: str) -> None:
        with self._lock:
            if self._closed:
                return
            self._add(self._channel(key, schema), payload, log_time_ns)
            self.counts[schema or "invalid"] += 1

    def attach(self, node: Node, messages: bool = True) -> None:
        """Record every liveliness change of `node`'s cell from now on, and every sample
        (`messages=False`: a CellView feeds them, with its views).
        """
        if messages:
            node.subscribe_raw(node.keys.all, self.write)
        prefix = node.keys.alive("")

        def on_alive(key: str, alive: bool) -> None:
            self.write_liveliness(key, key[len(prefix):], alive, time.time_ns())

        node.watch_alive_all(on_alive)

    def close(self) -> None:
        """Finish the MCAP summary and close the file (idempotent)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._writer.finish()
            self._file.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_records(path: Path) -> Iterator[Record]:
    """Every record of an MCAP file in log-time order."""
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"no recording at {path}")
    with open(path, "rb") as f:
        try:
            reader = make_reader(f)
            for schema, channel, message in reader.iter_messages(log_time_order=True):
                topic = channel.topic
                if schema is None and topic.endswith(INVALID_SUFFIX):
                    topic = topic[: -len(INVALID_SUFFIX)]  # the key it came on
                yield Record(topic, message.log_time, bytes(message.data),
                             schema.name if schema is not None else "")
        except RecordingError:
            raise
        except Exception as exc:  # mcap raises several types on a damaged file
            raise RecordingError(f"{path} is not a readable MCAP file: {exc}") from exc


def replay(path: Path, node: Node, rate: float | None = 1.0,
           stop: threading.Event | None = None, linger_s: float = 0.3) -> Counter[str]:
    """Publish a recording again through `node`; returns counts by kind.

    Args:
        path: the MCAP file.
        node: the node that publishes (its cell's keys).
        rate: 1.0 keeps the recorded timing, 2.0 plays twice as fast, None as fast as possible.
        linger_s: wait this long before the replayed liveliness tokens still declared at
            the end go away. Samples and liveliness travel separately in Zenoh; without
            the wait a receiver can see a node die before its last samples arrive.
        stop: set it to end the replay early.
    """
    if rate is not None and not rate > 0:
        raise RecordingError(f"replay rate must be > 0 (or max), got {rate}")
    counts: Counter[str] = Counter()
    tokens: dict[str, object] = {}
    t0_log = t0_wall = None
    try:
        for rec in read_records(path):
            if stop is not None and stop.is_set():
                break
            if rate is not None:
                if t0_log is None:
                    t0_log, t0_wall = rec.log_time_ns, time.perf_counter()
                due = t0_wall + (rec.log_time_ns - t0_log) / 1e9 / rate
                while (wait := due - time.perf_counter()) > 0:
                    time.sleep(min(wait, 0.05))
            if rec.schema == "Liveliness":
                state = json.loads(rec.payload)
                if state["alive"] and rec.key not in tokens:
                    tokens[rec.key] = node.session.liveliness().declare_token(rec.key)
                elif not state["alive"] and rec.key in tokens:
                    tokens.pop(rec.key).undeclare()  # type: ignore[attr-defined]
                counts["liveliness"] += 1
                continue
            if rec.schema.startswith(VIEW_PREFIX):
                counts["view"] += 1  # drawn from the messages, not a message of the cell
                continue
            node.put_raw(rec.key, rec.payload)
            counts[rec.schema or "invalid"] += 1
    finally:
        if tokens and linger_s > 0:
            time.sleep(linger_s)
        for tok in tokens.values():
            tok.undeclare()  # type: ignore[attr-defined]
    return counts
