"""The cell as Foxglove sees it: its messages and perception's frames, drawn as Foxglove's
well-known schemas, on any number of sinks (a `LiveServer`, a `Recorder`, or both).

Per message: the JSON message itself on its key (with its JSON Schema); a HandState
also redraws the hands (`view/hands`, SceneUpdate); a RobotState the arm (`view/arm`,
SceneUpdate with the workspace box) and its link frames (`view/tf`, FrameTransforms),
at most `view_hz` times a second (the RobotStates keep their own rate). Per frame:
the depth image with the tracked hands drawn (`view/image`, RawImage bgr8) and, on
request, the depth itself (`view/depth`, RawImage 16UC1 mm). Invalid payloads are
counted and kept by the sinks that keep them (a recording's `<key>/_invalid`).
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections import Counter
from collections.abc import Sequence

import numpy as np

from bridge.codec import decode, encode
from bridge.foxglove import views
from bridge.keys import Keys
from bridge.messages import HandState, InvalidMessage, RobotState

log = logging.getLogger(__name__)


class CellView:
    """Draws one cell's messages and frames on `sinks`; thread-safe."""

    def __init__(self, sinks: Sequence, keys: Keys, links=None, workspace=None, depth: bool = False,
                 view_hz: float = 30.0):
        """Draw on `sinks`.

        Args:
            sinks: objects with `message(key, payload, type, t_ns)` and `view(topic, msg, t_ns)`
                (and optionally `invalid(key, payload, t_ns)`).
            keys: the cell's keys (the view topics are `keys.view(name)`).
            links: a `robot.link_frames.LinkFrames` for the arm's frames (None: no tf).
            workspace: the TCP workspace box `(lo, hi)` [m] to draw, or None.
            depth: also send each frame's depth as a 16-bit image.
            view_hz: most arm redraws a second.
        """
        self.sinks = list(sinks)
        self.keys = keys
        self.links = links
        self.workspace = workspace
        self.depth = depth
        self.min_period_ns = int(1e9 / view_hz) if view_hz > 0 else 0
        self._last_arm_ns: int | None = None
        self._lock = threading.Lock()
        self._queue: queue.Queue | None = None
        self.counts: Counter[str] = Counter()

    # -- inputs ------------------------------------------------------------------------------
    def on_payload(self, key: str, payload: bytes, t_ns: int) -> None:
        """A payload received on `key` (e.g. a Zenoh subscriber's callback)."""
        try:
            msg = decode(payload)
        except InvalidMessage:
            self.counts["invalid"] += 1
            for s in self.sinks:
                if hasattr(s, "invalid"):
                    s.invalid(key, payload, t_ns)
            return
        self._message(key, payload, msg, t_ns)

    def on_message(self, key: str, msg, t_ns: int, payload: bytes | None = None) -> None:
        """A message object of this process, with its payload if it was encoded already
        (else encoded here).
        """
        self._message(key, encode(msg) if payload is None else payload, msg, t_ns)

    def on_frame(self, frame, result, t_ns: int) -> None:
        """A depth frame and perception's result on it."""
        from perception.draw import draw_result

        img = views.image(draw_result(frame, result, 1), frame.stamp_ns)
        self._view("image", img, t_ns)
        if self.depth:
            self._view("depth", views.depth_image(frame.depth, frame.stamp_ns), t_ns)

    def post(self, key: str, msg, t_ns: int) -> None:
        """`on_message` later, on the view's own thread: for a caller that must not wait (the
        control tick). At most 64 wait; beyond that they are dropped and counted.
        """
        with self._lock:
            if self._queue is None:
                self._queue = queue.Queue(maxsize=64)
                threading.Thread(target=self._drain, name="cellview", daemon=True).start()
        try:
            self._queue.put_nowait((key, msg, t_ns))
        except queue.Full:
            self.counts["dropped"] += 1

    def _drain(self) -> None:
        while True:
            key, msg, t_ns = self._queue.get()
            try:
                self._message(key, encode(msg), msg, t_ns)
            except Exception as exc:  # noqa: BLE001 - a view must never take its node down
                self.counts["failed"] += 1
                log.warning("view of %s failed: %s", key, exc)

    def attach(self, node, skip: tuple[str, ...] = ()) -> None:
        """Draw every message of `node`'s cell from now on (a Zenoh subscription), but the
        keys in `skip` (those the node itself shows).
        """
        def on(key: str, payload: bytes, t_ns: int) -> None:
            if key not in skip:
                self.on_payload(key, payload, t_ns)

        node.subscribe_raw(node.keys.all, on)

    # -- drawing -----------------------------------------------------------------------------
    def _message(self, key: str, payload: bytes, msg, t_ns: int) -> None:
        self.counts[msg.TYPE] += 1
        for s in self.sinks:
            s.message(key, payload, msg.TYPE, t_ns)
        if isinstance(msg, HandState):  # its side's entity; the other side's stands until it expires
            self._view("hands", views.hands_scene([msg]), t_ns)
        elif isinstance(msg, RobotState):
            with self._lock:
                if self._last_arm_ns is not None and t_ns - self._last_arm_ns < self.min_period_ns:
                    return
                self._last_arm_ns = t_ns
            self._arm(msg, t_ns)

    def _arm(self, state: RobotState, t_ns: int) -> None:
        points = None
        if self.links is not None and len(state.q) == self.links.arm.nq:
            poses = self.links.poses(state.q)
            self._view("tf", views.arm_transforms(state.stamp_ns, poses), t_ns)
            if not state.arm_points:
                points = np.array([p for name, p, _ in poses if name.startswith("iiwa_link")
                                   or name == "tcp"])
        self._view("arm", views.arm_scene(state, points, self.workspace), t_ns)

    def _view(self, name: str, msg, t_ns: int) -> None:
        topic = self.keys.view(name)
        self.counts[f"view/{name}"] += 1
        for s in self.sinks:
            s.view(topic, msg, t_ns)


class NoView:
    """What `open_views` gives when no view is asked for: takes everything, draws nothing
    (and is false, so a caller can skip making the messages).
    """

    def __bool__(self) -> bool:
        return False

    def on_payload(self, key: str, payload: bytes, t_ns: int) -> None:
        """Nothing."""

    def on_message(self, key: str, msg, t_ns: int, payload: bytes | None = None) -> None:
        """Nothing."""

    def on_frame(self, frame, result, t_ns: int) -> None:
        """Nothing."""

    def post(self, key: str, msg, t_ns: int) -> None:
        """Nothing."""


def open_views(keys: Keys, mcap: str | None = None, foxglove_port: int | None = None,
               depth: bool = False, arm=None, workspace=None) -> tuple[CellView | NoView, list]:
    """A CellView on an MCAP file and/or a live Foxglove server, and the sinks to close.

    A `NoView` (and no sinks) when neither is asked for. `arm` is the `robot.model.ArmModel`
    whose link frames are drawn.
    """
    sinks: list = []
    if mcap:
        from pathlib import Path

        from bridge.recording import Recorder

        sinks.append(Recorder(Path(mcap)))
    if foxglove_port is not None:
        from bridge.foxglove import LiveServer

        try:
            server = LiveServer(foxglove_port)
        except Exception:
            for s in sinks:
                s.close()
            raise
        print(f"Foxglove: open ws://127.0.0.1:{server.port} (Open connection > Foxglove WebSocket)",
              flush=True)
        sinks.append(server)
    if not sinks:
        return NoView(), []
    from robot.link_frames import LinkFrames

    links = LinkFrames(arm) if arm is not None else LinkFrames()
    return CellView(sinks, keys, links=links, workspace=workspace, depth=depth), sinks


def open_controller_views(node, mcap: str | None = None, foxglove_port: int | None = None,
                          depth: bool = False, wired: bool = True) -> tuple[CellView | NoView, list]:
    """`open_views` for a controller node: its arm, its workspace, and its RobotStates.

    `wired`: the node runs on the wall clock with Zenoh; its RobotStates are queued from the
    tick (`post`) and everything else comes off the wire. Else (lockstep, no Zenoh) each
    RobotState is drawn as the node makes it, on the node's clock.
    """
    ws = node.config.controller.safety.workspace
    view, sinks = open_views(node.keys, mcap, foxglove_port, depth, node.arm, (ws.lo, ws.hi))
    if view and wired:
        node.on_state = lambda msg: view.post(node.keys.robot_state, msg, time.time_ns())
        view.attach(node.node, skip=(node.keys.robot_state,))
    elif view:
        node.on_state = lambda msg: view.on_message(node.keys.robot_state, msg, msg.stamp_ns)
    return view, sinks


def add_view_arguments(p, mcap: bool = True) -> None:
    """`--foxglove [PORT]` (and `--mcap-depth`) on a command."""
    from bridge.foxglove import DEFAULT_PORT

    p.add_argument("--foxglove", type=int, nargs="?", const=DEFAULT_PORT, default=None, metavar="PORT",
                   help=f"serve a live view to Foxglove on ws://127.0.0.1:PORT (default {DEFAULT_PORT}): "
                        "the depth image with the hands, the hands and arm in 3D, the messages")
    if mcap:
        p.add_argument("--mcap-depth", action="store_true",
                       help="with an MCAP: also record each depth frame (16-bit mm image)")
