"""The secure cell over real Zenoh sessions (loopback, mutual TLS, access control): those
who may not steer try to, and the arm does not move; the perception role steers it; the
operator role stops it; the observer still sees the arm's state."""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

from bridge.inbox import Inbox
from bridge.messages import HandState, RobotCommand, RobotState
from bridge.secure import init_secure
from bridge.transport import Node, TransportConfig, free_tcp_port
from robot.node import ControllerNode
from tests.conftest import wait_until

CELL = "sec"
pytestmark = pytest.mark.serial  # a 1 kHz control loop on the wall clock


def _palms(node: Node, dx: float = 0.2) -> None:
    """An engaging open palm held, then moved dx in x (30 Hz, real stamps)."""
    c = np.array([1.6, 0.1, 0.45])
    for i in range(40):
        p = c + [dx * max(0, i - 12) / 27, 0.0, 0.0]
        node.publish(node.keys.hand("right"), HandState(time.time_ns(), i + 1, "right", True, tuple(p),
                                                         (0.0, 0.0, 0.0, 1.0), "palm", 0.95, 0.95))
        time.sleep(1 / 30)


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    d = tmp_path_factory.mktemp("secure")
    init_secure(d / "cell", CELL)
    init_secure(d / "other", CELL)  # a CA the cell does not know
    ep = f"tls/127.0.0.1:{free_tcp_port()}"
    node = ControllerNode(transport=TransportConfig(listen=[ep], cell=CELL,
                                                    zenoh_config=d / "cell" / "controller.json5"))
    stop = threading.Event()
    th = threading.Thread(target=node.run_realtime, args=(120.0, stop), daemon=True)
    th.start()
    try:
        yield d, ep, node, th
    finally:
        stop.set()
        th.join(10)
        node.close()


def _tcp_travel(node: ControllerNode, since: int) -> float:
    q = np.array(node.trajectory[since:])[:, :7]
    p = np.array([node.arm.fk(x).translation for x in q[:: 20]])
    return float(np.linalg.norm(p - p[0], axis=1).max())


def _attempt(cfg: TransportConfig, node: ControllerNode) -> tuple[float, str]:
    since = len(node.trajectory)
    try:
        with Node("perception", cfg) as attacker:
            time.sleep(0.5)
            _palms(attacker)
            time.sleep(0.5)
    except Exception as exc:  # noqa: BLE001 - a refused session is one way to fail
        return 0.0, f"refused: {type(exc).__name__}"
    return _tcp_travel(node, since), "sent"


def test_only_the_perception_role_steers_and_the_operator_stops_it(cell, tmp_path):
    d, ep, node, th = cell
    tcp_ep = ep.replace("tls/", "tcp/")
    nocert = json.loads((d / "cell" / "perception.json5").read_text())
    tls = nocert["transport"]["link"]["tls"]
    for k in ("connect_private_key", "connect_certificate", "listen_private_key", "listen_certificate"):
        tls.pop(k)
    tls["enable_mtls"] = False
    (tmp_path / "nocert.json5").write_text(json.dumps(nocert))
    configs = {"TLS without a certificate": tmp_path / "nocert.json5",
               "a certificate of another CA": d / "other" / "perception.json5",
               "the observer role": d / "cell" / "observer.json5"}
    attackers = {"anonymous peer over TCP": TransportConfig(connect=[tcp_ep], cell=CELL)}
    attackers.update({name: TransportConfig(connect=[ep], cell=CELL, zenoh_config=f)
                      for name, f in configs.items()})
    accepted0 = node.hand_inbox.accepted
    for name, cfg in attackers.items():
        travel, how = _attempt(cfg, node)
        assert travel < 1e-3, (name, how, travel)  # [m]
    assert node.hand_inbox.accepted == accepted0  # not one of their HandStates reached the policy
    assert th.is_alive()

    # the observer sees the arm's state
    states: list[RobotState] = []
    with Node("observer", TransportConfig(connect=[ep], cell=CELL,
                                          zenoh_config=d / "cell" / "observer.json5")) as obs:
        obs.subscribe(obs.keys.robot_state, Inbox(RobotState), lambda _k, m: states.append(m))
        assert wait_until(lambda: len(states) >= 5)

    # the perception role steers it
    travel, _ = _attempt(TransportConfig(connect=[ep], cell=CELL,
                                         zenoh_config=d / "cell" / "perception.json5"), node)
    assert travel > 0.1  # the hand moved 0.2 m (x1): the TCP followed

    # the operator role stops it, and it stays stopped
    with Node("operator", TransportConfig(connect=[ep], cell=CELL,
                                          zenoh_config=d / "cell" / "operator.json5")) as op:
        assert op.wait_for_subscriber(op.keys.robot_command, 10)
        op.publish(op.keys.robot_command, RobotCommand(time.time_ns(), time.time_ns() // 1000, "stop", "op"))
        assert wait_until(lambda: node.policy.stopped)
    travel, _ = _attempt(TransportConfig(connect=[ep], cell=CELL,
                                         zenoh_config=d / "cell" / "perception.json5"), node)
    assert travel < 1e-3 and th.is_alive()


def test_through_the_router_only_what_a_role_may_put_gets_through(cell):
    """Two hosts' setup: nodes are clients of the router; the router's ACL checks each
    sender, the nodes take what the router forwards."""
    import zenoh

    d = cell[0] / "cell"
    ep = f"tls/127.0.0.1:{free_tcp_port()}"
    router = zenoh.open(TransportConfig(mode="router", listen=[ep], cell=CELL,
                                        zenoh_config=d / "router.json5").to_zenoh())
    got: list[int] = []
    counts: dict[str, int] = {}
    try:
        with Node("controller", TransportConfig(mode="client", connect=[ep], cell=CELL,
                                                zenoh_config=d / "controller.json5")) as ctl:
            ctl.subscribe(ctl.keys.hand("right"), Inbox(HandState), lambda _k, m: got.append(m.seq))
            for role in ("observer", "operator", "perception"):
                before = len(got)
                with Node(role, TransportConfig(mode="client", connect=[ep], cell=CELL,
                                                zenoh_config=d / f"{role}.json5")) as n:
                    n.wait_for_subscriber(n.keys.hand("right"), 5)
                    for i in range(1, 6):
                        n.publish(n.keys.hand("right"), HandState(time.time_ns(), i, "right", True))
                        time.sleep(0.02)
                    time.sleep(0.5)
                counts[role] = len(got) - before
    finally:
        router.close()
    assert counts == {"observer": 0, "operator": 0, "perception": 5}
