"""The assembly cell's inputs over Zenoh: the top view's AssemblyStep and HandStates.

`CellLink` subscribes a bridge `Node` to the cell's perception keys
(`gesturearm/<cell>/perception/assembly` and `.../perception/hand/<side>`)
through validating inboxes: a bad or stale sample is dropped and counted there
and never reaches the state machine. Valid messages queue up as they arrive;
`pump` hands them to the `AssemblyCell` (and to `on_hand`, e.g. the robot's
speed and separation monitoring) in stamp order, each at its own stamp as the
cell's clock, hands before the step of the same frame. In lockstep, `pump`
first waits (bounded) until a given number of messages has arrived, so a
simulation run over Zenoh makes the same decisions as one fed directly.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from bridge.inbox import Inbox
from bridge.messages import SIDES, AssemblyStep, HandState
from bridge.transport import Node, TransportError
from robot.assembly import AssemblyCell


class CellLink:
    """Zenoh subscriptions feeding one AssemblyCell."""

    def __init__(self, node: Node, cell: AssemblyCell,
                 on_hand: Callable[[HandState], None] | None = None):
        self.cell, self.on_hand = cell, on_hand
        self.steps, self.hands = Inbox(AssemblyStep), Inbox(HandState)
        self.received = 0  # valid messages that arrived
        self._queue: list = []
        self._cond = threading.Condition()
        node.subscribe(node.keys.assembly, self.steps, self._arrived)
        for side in SIDES:
            node.subscribe(node.keys.hand(side), self.hands, self._arrived)
        self.keys = [node.keys.assembly] + [node.keys.hand(s) for s in SIDES]

    def _arrived(self, _key: str, msg) -> None:
        with self._cond:
            self._queue.append(msg)
            self.received += 1
            self._cond.notify_all()

    @property
    def dropped(self) -> dict[str, int]:
        """Samples the inboxes refused, by reason."""
        return dict(self.steps.dropped + self.hands.dropped)

    def pump(self, expect: int | None = None, timeout_s: float = 5.0) -> int:
        """Deliver every queued message; returns how many. With `expect`, first wait until
        `expect` messages have arrived in all since the link was made (lockstep), and
        raise TransportError if they have not within `timeout_s`.
        """
        with self._cond:
            if expect is not None:
                deadline = time.monotonic() + timeout_s
                while self.received < expect:
                    left = deadline - time.monotonic()
                    if left <= 0.0:
                        raise TransportError(
                            f"cell link: {self.received} of {expect} messages arrived within "
                            f"{timeout_s} s on {', '.join(self.keys)} (dropped: {self.dropped})")
                    self._cond.wait(left)
            batch, self._queue = self._queue, []
        batch.sort(key=lambda m: (m.stamp_ns, isinstance(m, AssemblyStep)))
        for msg in batch:
            now_s = msg.stamp_ns * 1e-9
            if isinstance(msg, AssemblyStep):
                self.cell.on_step(msg, now_s)
            else:
                self.cell.on_hand(msg, now_s)
                if self.on_hand is not None:
                    self.on_hand(msg)
        return len(batch)
