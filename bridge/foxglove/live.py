"""A live view of the cell in Foxglove: the SDK's WebSocket server as a sink.

Open Foxglove (app or https://app.foxglove.dev), "Open connection", Foxglove
WebSocket, `ws://HOST:PORT` (default 8765). The server serves only what is logged
while a client is connected, and never blocks the caller: a slow client loses
messages in the SDK's per-client backlog, not the node its time.

Each topic gets one channel: the cell's JSON messages with their JSON Schema (as in
the MCAP recordings), the views (`bridge.foxglove.views`) with their protobuf schema.
"""

from __future__ import annotations

import json
import threading

import foxglove

from bridge.errors import GesturearmError
from bridge.jsonschema import schema_for
from bridge.messages import MESSAGE_TYPES

DEFAULT_PORT = 8765


class LiveServer:
    """Foxglove WebSocket server on `host:port` (port 0: any free one, see `port`)."""

    def __init__(self, port: int = DEFAULT_PORT, host: str = "127.0.0.1", name: str = "gesturearm"):
        self._context = foxglove.Context()
        try:
            self._server = foxglove.start_server(name=name, host=host, port=port, context=self._context)
        except Exception as exc:  # the SDK raises its own error types for a port in use
            raise GesturearmError(f"cannot start the Foxglove server on {host}:{port}: {exc}") from exc
        self._channels: dict[str, foxglove.Channel] = {}
        self._lock = threading.Lock()
        self.counts: dict[str, int] = {}

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return self._server.port

    def _channel(self, topic: str, schema, encoding: str) -> foxglove.Channel:
        ch = self._channels.get(topic)
        if ch is None:
            with self._lock:
                ch = self._channels.get(topic)
                if ch is None:
                    ch = foxglove.Channel(topic, schema=schema, message_encoding=encoding,
                                          context=self._context)
                    self._channels[topic] = ch
        return ch

    def view(self, topic: str, msg, log_time_ns: int) -> None:
        """Log a Foxglove message (`foxglove.messages.*`) on `topic`."""
        self._channel(topic, msg.get_schema(), "protobuf").log(msg.encode(), log_time=log_time_ns)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def message(self, key: str, payload: bytes, type_name: str, log_time_ns: int) -> None:
        """Log one of the cell's JSON messages (already validated) on its key."""
        schema = foxglove.Schema(name=type_name, encoding="jsonschema",
                                 data=json.dumps(schema_for(MESSAGE_TYPES[type_name])).encode())
        self._channel(key, schema, "json").log(payload, log_time=log_time_ns)
        self.counts[key] = self.counts.get(key, 0) + 1

    def invalid(self, key: str, payload: bytes, log_time_ns: int) -> None:
        """Log a payload that did not decode on `<key>/_invalid`, as received."""
        self._channel(key + "/_invalid", None, "x-gesturearm-invalid").log(payload, log_time=log_time_ns)
        self.counts["invalid"] = self.counts.get("invalid", 0) + 1

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self._server is not None:
            server, self._server = self._server, None
            server.stop()

    def __enter__(self) -> LiveServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
