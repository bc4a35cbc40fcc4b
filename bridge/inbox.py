"""Validation at the boundary: decode, drop and count bad or stale samples, never raise.

An `Inbox` is what a node's subscriber callback feeds: every payload is
decoded and validated; a bad one is dropped, counted by reason and logged at
most once per second per reason; a duplicate or older `seq` from the same key
is dropped as `stale_seq` (a replay), unless its stamp is newer than the last
accepted one's: a restarted publisher counts its seq from 1 again (counted in
`restarts`). A stamp more than a second ahead of this host's clock is dropped as
`future_stamp`, a seq more than 1000 past the last as `seq_jump` (the third in a
row, one by one, is taken: a publisher that lost many samples). The newest valid
message is kept per key.

A subscriber that learns of the restart some other way (liveliness) may call
`reset_seq`, but that cannot be relied on alone: the lost token is seen when
Zenoh's lease runs out, seconds after the kill, and the last samples of the old
publisher may be handled after it, so a reset alone left the new publisher's
samples all dropped until its seq passed the old one's.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter

from bridge.codec import decode
from bridge.messages import InvalidMessage, Message

log = logging.getLogger("gesturearm.bridge")


class Inbox:
    """Thread-safe latest-value store with drop counters (what a control loop reads)."""

    def __init__(self, expected: type | None = None, log_period_s: float = 1.0,
                 max_future_s: float | None = 1.0, max_seq_jump: int | None = 1000, clock=time.time_ns):
        """An inbox for one message type.

        Args:
            expected: the message type this key carries (others: `unexpected_type`).
            log_period_s: log each drop reason at most this often.
            max_future_s: drop messages stamped further ahead of `clock` (`future_stamp`);
                None: no check (a lockstep clock of its own).
            max_seq_jump: drop a seq further ahead of the last one (`seq_jump`); the third
                of such in a row, one by one, is taken (a publisher that lost many
                samples, not one forged one).
            clock: the receiving host's clock [ns since the epoch].
        """
        self.expected = expected
        self.log_period_s = log_period_s
        self.max_future_ns = None if max_future_s is None else round(max_future_s * 1e9)
        self.max_seq_jump = max_seq_jump
        self.clock = clock
        self._jump: dict[str, tuple[int, int]] = {}  # per key: the jumped-to seq, how many in a row
        self.dropped: Counter[str] = Counter()
        self.accepted = 0
        self._latest: dict[str, Message] = {}
        self._last: dict[str, tuple[int, int]] = {}  # per key: seq and stamp of the newest
        self.restarts: Counter[str] = Counter()  # per key: seq went back with a newer stamp
        self._last_log: dict[str, float] = {}
        self._lock = threading.Lock()

    def offer(self, key: str, payload: bytes) -> Message | None:
        """Validate `payload` received on `key`; returns the message or None if dropped."""
        try:
            msg = decode(payload, self.expected)
        except InvalidMessage as exc:
            self._drop(exc.reason, f"{key}: {exc}")
            return None
        except Exception as exc:  # noqa: BLE001 - a receiver must never die on input
            self._drop("internal_error", f"{key}: {type(exc).__name__}: {exc}")
            return None
        if self.max_future_ns is not None and (ahead := msg.stamp_ns - self.clock()) > self.max_future_ns:
            self._drop("future_stamp", f"{key}: stamped {ahead / 1e9:.3f} s ahead of this host's clock")
            return None
        restarted = jumped = False
        with self._lock:
            last, last_stamp = self._last.get(key, (None, None))
            if last is not None and self.max_seq_jump is not None and msg.seq > last + self.max_seq_jump:
                run_seq, run = self._jump.get(key, (None, 0))
                run = run + 1 if run_seq is not None and msg.seq == run_seq + 1 else 1
                self._jump[key] = (msg.seq, run)
                jumped = run < 3
            else:
                self._jump.pop(key, None)
            stale = last is not None and msg.seq <= last
            if stale and msg.seq < last and msg.stamp_ns > last_stamp:
                stale, restarted = False, True
                self.restarts[key] += 1
            if not stale and not jumped:
                self._jump.pop(key, None)
                self._last[key] = (msg.seq, msg.stamp_ns)
                self._latest[key] = msg
                self.accepted += 1
        if restarted:
            log.info("publisher restarted on %s: seq %d after %d, newer stamp", key, msg.seq, last)
        if stale:
            self._drop("stale_seq", f"{key}: seq {msg.seq} <= last {last} (a replay or a duplicate)")
            return None
        if jumped:
            self._drop("seq_jump", f"{key}: seq {msg.seq} jumps {msg.seq - last} past the last {last}")
            return None
        return msg

    def latest(self, key: str) -> Message | None:
        """Newest valid message on `key` (None before the first)."""
        with self._lock:
            return self._latest.get(key)

    def reset_seq(self, key: str) -> None:
        """Forget the last seq of `key` (a publisher restarted and counts from 0 again)."""
        with self._lock:
            self._last.pop(key, None)

    def _drop(self, reason: str, detail: str) -> None:
        with self._lock:
            self.dropped[reason] += 1
            now = time.monotonic()
            if now - self._last_log.get(reason, -1e9) < self.log_period_s:
                return
            self._last_log[reason] = now
            count = self.dropped[reason]
        log.warning("dropped message (%s, %d so far): %s", reason, count, detail[:200])
