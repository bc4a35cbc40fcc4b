"""The controller node: HandStates and RobotCommands from Zenoh in, joint commands out.

Zenoh callbacks only queue what arrives (already validated by an `Inbox`);
the control loop, on one thread, drains the queue at each tick, so the
controller is never touched concurrently. Two ways to run:

- `run_realtime(duration_s)`: ticks on the wall clock at the control period;
  input age is measured on this host's clock at receipt.
- lockstep (`run_lockstep(items)` or `deliver`/`advance` by hand): time is
  the capture stamp of the messages, so the same message sequence gives the
  same joint trajectory bit for bit, live or replayed from a recording.

The node publishes a RobotState every `state_period_ticks` ticks and records,
for each HandState that moved the arm, the time from its capture stamp to the
joint command derived from it (`latency_ns`).
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from bridge.geometry import quat_xyzw_from_matrix
from bridge.inbox import Inbox
from bridge.keys import Keys
from bridge.messages import GestureState, HandState, RobotCommand, RobotState
from bridge.transport import Node, TransportConfig
from robot.controller import Controller, ControllerConfig, Tick
from robot.model import ArmModel
from robot.proximity import ProximityConfig, ProximityMonitor
from robot.safety import Status
from robot.teleop import Decision, TeleopConfig, TeleopPolicy

log = logging.getLogger("gesturearm.controller")

_STOP_REASONS = ("stale_input", "perception_lost")


class TickRecord(NamedTuple):
    """One control tick, as the node logs it."""

    t_ns: int  # [ns] the tick's time
    dq: np.ndarray  # [rad/s] commanded joint velocities
    ddq: np.ndarray  # [rad/s^2] commanded joint accelerations
    status: int  # the controller's `Status` code
    engaged: bool  # a hand was steering


class StatusChange(NamedTuple):
    """The controller's status when it changed."""

    t_ns: int
    status: str  # `Status` name
    engaged: bool


class Move(NamedTuple):
    """A move the policy asked for (pointing, hello, home, ...)."""

    t_ns: int
    action: str
    reason: str
    goal: np.ndarray | None  # [m] the goal position, world frame (None: no position)
    clamped: bool  # the goal was clamped into the workspace
    reachable: bool


@dataclass
class ControllerNodeConfig:
    """Settings of the controller node."""

    controller: ControllerConfig = field(default_factory=ControllerConfig)
    teleop: TeleopConfig = field(default_factory=TeleopConfig)
    perception_node: str = "perception"  # whose liveliness token to watch
    proximity: ProximityConfig = field(default_factory=ProximityConfig)
    proximity_period_ticks: int = 10  # the separation is re-checked every 10 ms
    state_period_ticks: int = 20  # RobotState at 50 Hz with a 1 ms tick
    record: bool = True  # keep the commanded trajectory (for tests and reports)


@dataclass(frozen=True)
class AliveChange:
    """The perception node's liveliness token appeared or went."""

    alive: bool


class ControllerNode:
    """Teleop policy + controller (+ optional PyBullet world) behind a Zenoh node."""

    def __init__(self, config: ControllerNodeConfig | None = None,
                 transport: TransportConfig | None = None, node: Node | None = None,
                 world: Any = None, arm: ArmModel | None = None, connect: bool = True):
        self.config = cfg = config or ControllerNodeConfig()
        self.arm = arm or ArmModel()
        q0 = self.arm.q_home()
        self.controller = Controller(self.arm, q0, cfg.controller)
        self.policy = TeleopPolicy(cfg.teleop)
        self.proximity = ProximityMonitor(self.arm, cfg.proximity)
        self.min_hand_distance_m = np.inf  # over the run
        self.world = world
        if world is not None:
            world.reset_arm(q0, cfg.controller.gripper_open)
        self.dt_ns = round(cfg.controller.dt_s * 1e9)
        self.hand_inbox = Inbox(HandState)
        # commands come from several senders (the CLI, the MQTT and ROS 2 bridges), each counting
        # its own seq: a jump between them is no forgery
        self.command_inbox = Inbox(RobotCommand, max_seq_jump=None)
        self.gesture_inbox = Inbox(GestureState)
        self._ack_until_ns: int | None = None  # the gripper's acknowledge, open until then
        self._queue: deque[tuple[int, object]] = deque()
        self._items = threading.Event()
        self.ticks = 0
        self.superseded = 0  # HandStates skipped in real time because a newer one had come
        self.seq = 0
        self.latency_ns: list[int] = []
        self.moves: list[Move] = []
        self.trajectory: list[np.ndarray] = []
        self.ticks_log: list[TickRecord] = []  # every tick
        self.status_log: list[StatusChange] = []  # on change
        self._pending_stamp: int | None = None
        self._perception_stamp = 0
        self._last_status: tuple[str, bool] | None = None
        self._q_cmd = np.array(q0, dtype=float)  # newest commanded joint positions
        self.measure_latency = False  # set by run_realtime (stamps and clock are comparable)
        # called with each RobotState as it is published (also without Zenoh): a viewer's hook
        self.on_state: Callable[[RobotState], None] | None = None
        self.commands_log: list[tuple[int, str, str]] = []  # (rx_ns, command, source)
        self.node = node
        self.keys = node.keys if node is not None else Keys(transport.cell if transport else "default")
        self._own_node = False
        if node is None and connect:
            self.node = Node("controller", transport)
            self.keys = self.node.keys
            self._own_node = True
        if self.node is not None:
            keys = self.node.keys
            for side in ("left", "right"):  # the steering hand, and both for proximity
                self.node.subscribe(keys.hand(side), self.hand_inbox, self._enqueue)
                self.node.subscribe(keys.gesture(side), self.gesture_inbox, self._enqueue)
            self.node.subscribe(keys.robot_command, self.command_inbox, self._enqueue)
            self.node.watch_alive(cfg.perception_node,
                                  lambda up: self._enqueue("", AliveChange(up)))

    # -- inputs (any thread) -----------------------------------------------------------------
    def _enqueue(self, _key: str, item: object) -> None:
        self._queue.append((time.time_ns(), item))
        self._items.set()

    def pop(self, timeout_s: float) -> tuple[int, object] | None:
        """Oldest queued input (receive time, item), waiting up to `timeout_s`."""
        if not self._queue:
            self._items.clear()
            if not self._queue and not self._items.wait(timeout_s):
                return None
        try:
            return self._queue.popleft()
        except IndexError:
            return None

    def received(self, n_hand_states: int, timeout_s: float = 5.0):
        """Yield queued inputs as they arrive until `n_hand_states` HandStates have come.

        Stops early (without error) when nothing arrives for `timeout_s`. For lockstep
        runs fed over Zenoh: `node.run_lockstep(node.received(n))`.
        """
        seen = 0
        while seen < n_hand_states:
            got = self.pop(timeout_s)
            if got is None:
                log.warning("lockstep input ended after %d of %d HandStates", seen, n_hand_states)
                return
            item = got[1]
            seen += isinstance(item, HandState)
            yield item

    # -- control thread ----------------------------------------------------------------------
    def deliver(self, item: object, rx_ns: int) -> None:
        """Apply one input received at `rx_ns` (node clock)."""
        if isinstance(item, HandState):
            self.proximity.on_hand(item, rx_ns)
            tcp_now = self.arm.fk(self._q_cmd)
            self._apply(self.policy.on_hand(item, rx_ns, tcp_now), item.stamp_ns)
        elif isinstance(item, GestureState):
            self._apply(self.policy.on_gesture(item, self.arm.fk(self._q_cmd), rx_ns), 0)
        elif isinstance(item, RobotCommand):
            self.commands_log.append((rx_ns, item.command, item.source))
            if item.command == "home" and self.policy.stopped:
                log.warning("'home' refused: stopped (send 'resume' first)")
                return
            self._apply(self.policy.on_command(item.command), 0)
            if item.command == "stop":  # whatever moves (a follow, a pointing's move, home) halts
                self._apply(Decision("hold"), 0)
            elif item.command == "home":
                self._apply(Decision("home"), 0)
        elif isinstance(item, AliveChange):
            if not item.alive:  # a restarted perception node counts its seq from 1 again
                for side in ("left", "right"):
                    self.hand_inbox.reset_seq(self.keys.hand(side))
                    self.gesture_inbox.reset_seq(self.keys.gesture(side))
            self._apply(self.policy.on_perception_alive(item.alive), 0)

    def _apply(self, d: Decision, stamp_ns: int) -> None:
        if d.action == "target":
            q = d.target
            quat = quat_xyzw_from_matrix(q.rotation)
            try:
                # the controller judges staleness by this stamp: use the node clock at receipt
                self.controller.set_target(q.translation, quat, max(self._now_ns, 0))
            except Exception as exc:  # noqa: BLE001 - InvalidTarget is counted by the controller
                log.warning("target rejected: %s", exc)
                return
            self._pending_stamp = stamp_ns
            self._perception_stamp = stamp_ns
        elif d.action == "hold":
            self.controller.hold()
            log.info("hold: %s", d.reason)
        elif d.action in ("move", "home"):
            goal = d.target if d.action == "move" else self.arm.fk(self.arm.q_home())
            p, clamped = self.config.controller.safety.workspace.clamp(goal.translation)
            goal = pin.SE3(goal.rotation, p)
            ok = self.controller.move_to(goal)
            self.moves.append(Move(self._now_ns, d.action, d.reason, p.copy(), bool(clamped), ok))
            log.info("%s (%s) to %s%s%s", d.action, d.reason, np.round(p, 3),
                     " (clamped into the workspace)" if clamped else "", "" if ok else ": unreachable")
        elif d.action == "acknowledge":
            self.controller.set_gripper(0.0)  # a nod of the gripper: close, then open again
            self._ack_until_ns = self._now_ns + 500_000_000
            self.moves.append(Move(self._now_ns, d.action, d.reason, None, False, True))

    _now_ns = 0

    def advance(self, now_ns: int) -> Tick:
        """One control tick at `now_ns` (node clock)."""
        self._now_ns = now_ns
        self._apply(self.policy.check(now_ns), 0)
        if self._ack_until_ns is not None and now_ns >= self._ack_until_ns:
            self.controller.set_gripper(self.config.controller.gripper_open)
            self._ack_until_ns = None
        if self.ticks % self.config.proximity_period_ticks == 0:
            self.controller.set_speed_scale(self.proximity.scale(self._q_cmd, now_ns))
            self.min_hand_distance_m = min(self.min_hand_distance_m, self.proximity.min_distance_m)
        tick = self.controller.step(now_ns)
        if self.world is not None:
            self.world.command(tick.q, tick.dq, tick.finger)
            self.world.step()
        self._q_cmd = tick.q
        if self._pending_stamp is not None:
            if self.measure_latency:
                self.latency_ns.append(time.time_ns() - self._pending_stamp)
            self._pending_stamp = None
        status = self.status_label(tick)
        if (status, self.policy.engaged) != self._last_status:
            self._last_status = (status, self.policy.engaged)
            self.status_log.append(StatusChange(now_ns, status, self.policy.engaged))
        if self.config.record:
            self.trajectory.append(np.append(tick.q, tick.finger))
            self.ticks_log.append(TickRecord(now_ns, tick.dq.copy(), tick.ddq.copy(), int(tick.status),
                                   self.policy.engaged))
        if (self.node is not None or self.on_state is not None) and \
                self.ticks % self.config.state_period_ticks == 0:
            self._publish_state(now_ns, tick, status)
        self.ticks += 1
        return tick

    def status_label(self, tick: Tick) -> str:
        """The status to report: why the arm holds when the clutch let go, else the tick's."""
        if not self.policy.engaged and self.policy.reason in _STOP_REASONS:
            return Status.STALE_INPUT.label
        return tick.status.label

    def _publish_state(self, now_ns: int, tick: Tick, status: str) -> None:
        self.seq += 1
        tcp = self.arm.fk(tick.q)
        msg = RobotState(
            stamp_ns=max(now_ns, 0), seq=self.seq, q=tuple(tick.q.tolist()),
            dq=tuple(np.clip(tick.dq, -19.9, 19.9).tolist()),
            tcp_position=tuple(tcp.translation.tolist()),
            tcp_orientation=quat_xyzw_from_matrix(tcp.rotation), gripper=float(np.clip(tick.finger, 0, 0.2)),
            mode=tick.mode.value, status=status, perception_stamp_ns=self._perception_stamp,
        )
        if self.on_state is not None:
            try:
                self.on_state(msg)
            except Exception as exc:  # noqa: BLE001 - a viewer's hiccup must not stop control
                log.warning("RobotState not shown: %s", exc)
        if self.node is None:
            return
        try:
            self.node.publish(self.node.keys.robot_state, msg)
        except Exception as exc:  # noqa: BLE001 - a publishing hiccup must not stop control
            log.warning("RobotState not published: %s", exc)

    # -- loops -------------------------------------------------------------------------------
    def run_realtime(self, duration_s: float | None = None,
                     stop: threading.Event | None = None) -> None:
        """Tick on the wall clock until `duration_s` passes or `stop` is set."""
        period = self.config.controller.dt_s
        self.measure_latency = True
        t_end = None if duration_s is None else time.perf_counter() + duration_s
        t_next = time.perf_counter()
        while (stop is None or not stop.is_set()) and (t_end is None or t_next < t_end):
            self._drain_newest()
            self.advance(time.time_ns())
            t_next += period
            wait = t_next - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            elif wait < -0.05:  # far behind (e.g. the machine was busy): do not try to catch up
                t_next = time.perf_counter()

    def _drain_newest(self) -> None:
        """Deliver what arrived since the last tick; of several HandStates only the newest.

        The control loop reads the newest sample, not a backlog (a ring buffer of one
        per tick); commands and liveliness changes are all delivered, in order.
        """
        batch = []
        while self._queue:
            batch.append(self._queue.popleft())
        newest_hand = max((i for i, (_, it) in enumerate(batch) if isinstance(it, HandState)),
                          default=-1)
        for i, (rx_ns, item) in enumerate(batch):
            if isinstance(item, HandState) and i != newest_hand:
                self.superseded += 1
                continue
            self._now_ns = rx_ns
            self.deliver(item, rx_ns)

    def run_lockstep(self, items: Iterable[object], tail_s: float = 0.5) -> None:
        """Drive time by the inputs' stamps: tick up to each HandState's stamp, then apply it.

        Inputs without a stamp (liveliness changes) apply at the current time.
        After the last input, tick `tail_s` more seconds.
        """
        t = None
        for item in items:
            stamp = getattr(item, "stamp_ns", None) if isinstance(item, HandState) else None
            if stamp is not None:
                if t is None:
                    t = stamp
                while t < stamp:
                    self.advance(t)
                    t += self.dt_ns
            now = t if t is not None else 0
            self._now_ns = now
            self.deliver(item, now)
        if t is None:
            return
        for _ in range(round(tail_s * 1e9 / self.dt_ns)):
            self.advance(t)
            t += self.dt_ns

    def close(self) -> None:
        """Close the Zenoh session if this node opened it."""
        if self._own_node and self.node is not None:
            self.node.close()

    def __enter__(self) -> ControllerNode:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


