"""Zenoh sessions for gesturearm nodes: the shared flags, publishers, validated subscribers.

Every node and CLI command takes the same transport flags (like zenoh-python's
examples): `--connect`/`--listen ENDPOINT` (repeatable), `--mode peer|client`,
`--cell NAME`, `--zenoh-config FILE` (JSON5, passed through for TLS,
authentication and access control). Multicast scouting is off unless the
config file turns it on, so peers meet only through explicit endpoints.
Publishers are `express` (no batching: about half the latency on loopback).
"""

from __future__ import annotations

import argparse
import json
import logging
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from bridge.codec import encode as fast_encode
from bridge.errors import GesturearmError
from bridge.inbox import Inbox
from bridge.keys import Keys
from bridge.messages import Message, encode

log = logging.getLogger("gesturearm.bridge")


class TransportError(GesturearmError):
    """A session could not be opened or a config was wrong."""


@dataclass
class TransportConfig:
    """Where and how a node talks."""

    mode: str = "peer"
    connect: list[str] = field(default_factory=list)
    listen: list[str] = field(default_factory=list)
    cell: str = "default"
    zenoh_config: Path | None = None
    lease_ms: int | None = None  # transport lease; lower it to notice a frozen peer sooner
    # Zenoh's low-latency unicast transport (no batching or QoS lanes): p99 at 30 Hz on
    # loopback drops from ~0.95 to ~0.75 ms. Every peer of a session must agree, so it
    # is applied only without a config file (a file decides for itself).
    low_latency: bool = True

    def to_zenoh(self) -> zenoh.Config:
        """The zenoh.Config these settings describe."""
        if self.mode not in ("peer", "client", "router"):
            raise TransportError(f"mode must be peer, client or router, got {self.mode!r}")
        try:
            conf = zenoh.Config.from_file(str(self.zenoh_config)) if self.zenoh_config else zenoh.Config()
        except Exception as exc:  # zenoh raises its own ZError
            raise TransportError(f"cannot read zenoh config {self.zenoh_config}: {exc}") from exc
        conf.insert_json5("mode", json.dumps(self.mode))
        if self.connect:
            conf.insert_json5("connect/endpoints", json.dumps(self.connect))
        if self.listen:
            conf.insert_json5("listen/endpoints", json.dumps(self.listen))
        if self.zenoh_config is None:
            conf.insert_json5("scouting/multicast/enabled", "false")
            if self.low_latency:
                conf.insert_json5("transport/unicast/lowlatency", "true")
                conf.insert_json5("transport/unicast/qos/enabled", "false")
        if self.lease_ms is not None:
            conf.insert_json5("transport/link/tx/lease", str(int(self.lease_ms)))
        return conf


def free_tcp_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now (for tests and benchmarks)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def add_transport_args(parser: argparse.ArgumentParser) -> None:
    """Add the shared transport flags to a (sub)command parser."""
    g = parser.add_argument_group("transport (Eclipse Zenoh)")
    g.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable)")
    g.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help="endpoint to listen on, e.g. tcp/127.0.0.1:7448 (repeatable)")
    g.add_argument("--mode", choices=["peer", "client"], default="peer",
                   help="peer (default; explicit endpoints, no multicast) or client (via a router)")
    g.add_argument("--cell", default="default",
                   help="cell name in the keys gesturearm/<cell>/... (default: %(default)s)")
    g.add_argument("--zenoh-config", type=Path, default=None, metavar="FILE",
                   help="JSON5 Zenoh config (TLS, authentication, access control); flags override it")


def transport_from_args(args: argparse.Namespace) -> TransportConfig:
    """A TransportConfig from parsed shared flags."""
    return TransportConfig(mode=args.mode, connect=list(args.connect), listen=list(args.listen),
                           cell=args.cell, zenoh_config=args.zenoh_config)


class Node:
    """One Zenoh session with a name, a liveliness token, publishers and subscribers.

    Use as a context manager: `with Node("perception", cfg) as node: ...`.
    """

    def __init__(self, name: str, config: TransportConfig | None = None):
        self.name = name
        self.config = config or TransportConfig()
        self.keys = Keys(self.config.cell)
        try:
            self.session = zenoh.open(self.config.to_zenoh())
        except TransportError:
            raise
        except Exception as exc:
            raise TransportError(f"cannot open a zenoh session for '{name}': {exc}") from exc
        self._token = self.session.liveliness().declare_token(self.keys.alive(name))
        self._publishers: dict[tuple[str, bool], zenoh.Publisher] = {}
        self._undeclare: list = []

    def _publisher(self, key: str, express: bool = True) -> zenoh.Publisher:
        pub = self._publishers.get((key, express))
        if pub is None:
            pub = self.session.declare_publisher(
                key, express=express, congestion_control=zenoh.CongestionControl.BLOCK
            )
            self._publishers[(key, express)] = pub
        return pub

    def publish(self, key: str, msg: Message, express: bool = True, check: bool = False) -> None:
        """Encode `msg` and put it on `key`.

        The node's own messages are not validated again (the receivers validate all they
        take in); `check=True` runs the receivers' checks here first and raises
        `InvalidMessage` instead of putting a message they would drop.
        `express=False` lets Zenoh batch samples: about 1.7x the throughput of a
        saturated link, at the cost of latency (bulk transfer, not control).
        """
        self._publisher(key, express).put(encode(msg) if check else fast_encode(msg))

    def put_raw(self, key: str, payload: bytes, express: bool = True) -> None:
        """Put raw bytes (replay, tests of the receiving side)."""
        self._publisher(key, express).put(payload)

    def wait_for_subscriber(self, key: str, timeout_s: float = 10.0) -> bool:
        """Block until a subscriber matching `key` is known here (or the timeout passes).

        A peer's liveliness token can arrive before its subscriber declaration;
        samples put in between are not delivered to it.
        """
        pub = self._publisher(key)
        deadline = time.monotonic() + timeout_s
        while not pub.matching_status.matching:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.002)
        return True

    def subscribe(self, key: str, inbox: Inbox,
                  on_message: Callable[[str, Message], None] | None = None) -> None:
        """Feed every sample on `key` into `inbox` (validated there); call `on_message` if valid."""

        def callback(sample: zenoh.Sample) -> None:
            k = str(sample.key_expr)
            msg = inbox.offer(k, sample.payload.to_bytes())
            if msg is not None and on_message is not None:
                try:
                    on_message(k, msg)
                except Exception as exc:  # noqa: BLE001 - keep the subscriber alive
                    inbox._drop("handler_error", f"{k}: {type(exc).__name__}: {exc}")

        self._undeclare.append(self.session.declare_subscriber(key, callback))

    def subscribe_raw(self, key: str, callback: Callable[[str, bytes, int], None]) -> None:
        """Raw samples (key, payload, receive time) for the recorder and echo."""
        def cb(sample: zenoh.Sample) -> None:
            callback(str(sample.key_expr), sample.payload.to_bytes(), time.time_ns())

        self._undeclare.append(self.session.declare_subscriber(key, cb))

    def watch_alive(self, node: str, on_change: Callable[[bool], None]) -> None:
        """Call `on_change(True/False)` when `node`'s liveliness token appears or goes."""

        def cb(sample: zenoh.Sample) -> None:
            on_change(sample.kind == zenoh.SampleKind.PUT)

        sub = self.session.liveliness().declare_subscriber(self.keys.alive(node), cb, history=True)
        self._undeclare.append(sub)

    def watch_alive_all(self, on_change: Callable[[str, bool], None]) -> None:
        """Call `on_change(token_key, alive)` for every node of the cell that appears or goes."""

        def cb(sample: zenoh.Sample) -> None:
            on_change(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

        sub = self.session.liveliness().declare_subscriber(self.keys.alive_all, cb, history=True)
        self._undeclare.append(sub)

    def close(self) -> None:
        """Undeclare everything and close the session (idempotent)."""
        if self.session.is_closed():
            return
        for entity in self._undeclare:
            entity.undeclare()
        for pub in self._publishers.values():
            pub.undeclare()
        try:
            self._token.undeclare()
            self.session.close()
        except Exception as exc:  # noqa: BLE001 - e.g. a cut link makes close time out
            log.warning("zenoh session of '%s' did not close cleanly: %s", self.name, exc)

    def __enter__(self) -> Node:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
