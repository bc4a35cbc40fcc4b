"""Nodes in separate processes: through `gesturearm router`, and across two network namespaces.

The namespace test needs root and `ip netns`; it is skipped with the reason otherwise.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
import time
import uuid

import pytest

from bridge.inbox import Inbox
from bridge.messages import HandState
from bridge.transport import Node, TransportConfig, free_tcp_port
from tests.conftest import ROOT as PROJECT_ROOT

pytestmark = pytest.mark.serial  # processes and links timed on the wall clock

ROOT = str(PROJECT_ROOT)
ENV = {**os.environ, "PYTHONPATH": ROOT}
CLI = [sys.executable, "-m", "scenarios.cli"]

# A perception stand-in: open palms at 30 Hz, the hand drifting 2 cm/s, for `seconds`.
PALMS = """
import sys, time
from bridge.messages import HandState
from bridge.transport import Node, TransportConfig
mode, ep, cell, seconds = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
cfg = TransportConfig(mode=mode, cell=cell, **({"listen": [ep]} if mode == "peer" else {"connect": [ep]}))
with Node("perception", cfg) as node:
    key = node.keys.hand("right")
    print("ready", flush=True)
    node.wait_for_subscriber(key, 20.0)
    t0 = time.monotonic(); i = 0
    while time.monotonic() - t0 < seconds:
        i += 1
        x = 0.1 + 0.02 * (time.monotonic() - t0)
        node.publish(key, HandState(time.time_ns(), i, "right", True, (x, 0.2, 1.2),
                                    (0, 0, 0, 1.0), "palm", 0.95, 0.95))
        time.sleep(1 / 30)
    print("done", i, flush=True)
"""


def _popen(args, **kw) -> subprocess.Popen:
    return subprocess.Popen(args, cwd=ROOT, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def test_router_path_delivers_hand_states_and_echo_prints_them():
    port = free_tcp_port()
    ep = f"tcp/127.0.0.1:{port}"
    router = _popen(CLI + ["router", "--listen", ep, "--duration", "60"])
    procs = [router]
    try:
        assert "listening" in router.stdout.readline()
        echo = _popen(CLI + ["echo", "perception/hand/right", "--mode", "client", "--connect", ep,
                             "--cell", "rt", "--count", "3", "--duration", "30"])
        procs.append(echo)
        got: list[int] = []
        inbox = Inbox(HandState)
        with Node("controller", TransportConfig(mode="client", connect=[ep], cell="rt")) as node:
            node.subscribe(node.keys.hand("right"), inbox, lambda _k, m: got.append(m.seq))
            pub = _popen([sys.executable, "-c", PALMS, "client", ep, "rt", "2.0"])
            procs.append(pub)
            assert pub.stdout.readline().strip() == "ready"
            out, _ = pub.communicate(timeout=60)
            time.sleep(0.2)
        sent = int(out.split()[-1])
        assert sent > 30 and got == list(range(got[0], sent + 1))  # in order, none lost
        assert got[0] <= 2  # from the start (the publisher waited for a subscriber)
        lines, _ = echo.communicate(timeout=30)
        decoded = [json.loads(line) for line in lines.splitlines()]
        assert len(decoded) == 3 and all(d["type"] == "HandState" for d in decoded)
    finally:
        for p in procs:
            p.kill()
            p.wait(timeout=10)


def _netns_available() -> str | None:
    if os.geteuid() != 0:
        return "needs root for ip netns"
    if shutil.which("ip") is None:
        return "no 'ip' command (iproute2)"
    name = f"gaprobe{os.getpid()}"
    r = subprocess.run(["ip", "netns", "add", name], capture_output=True, text=True)
    if r.returncode != 0:
        return f"ip netns add not permitted here: {r.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", name], capture_output=True)
    return None


@pytest.fixture()
def two_namespaces():
    reason = _netns_available()
    if reason:
        pytest.skip(reason)
    tag = uuid.uuid4().hex[:6]
    a, b, va, vb = f"gaP{tag}", f"gaC{tag}", f"vP{tag}", f"vC{tag}"
    sh = lambda *c: subprocess.run(c, check=True, capture_output=True)  # noqa: E731
    try:
        sh("ip", "netns", "add", a)
        sh("ip", "netns", "add", b)
        sh("ip", "link", "add", va, "type", "veth", "peer", "name", vb)
        sh("ip", "link", "set", va, "netns", a)
        sh("ip", "link", "set", vb, "netns", b)
        for ns, dev, addr in ((a, va, "10.231.0.1/24"), (b, vb, "10.231.0.2/24")):
            sh("ip", "-n", ns, "addr", "add", addr, "dev", dev)
            sh("ip", "-n", ns, "link", "set", dev, "up")
            sh("ip", "-n", ns, "link", "set", "lo", "up")
        yield a, b, va
    finally:
        subprocess.run(["ip", "netns", "del", a], capture_output=True)
        subprocess.run(["ip", "netns", "del", b], capture_output=True)


def test_two_hosts_over_veth_hand_states_arrive_and_a_cut_link_stops_the_arm(two_namespaces,
                                                                           tmp_path):
    ns_p, ns_c, dev_p = two_namespaces
    ep = "tcp/10.231.0.1:7447"
    summary = str(tmp_path / "controller.json")
    pub = _popen(["ip", "netns", "exec", ns_p, sys.executable, "-c", PALMS, "peer", ep, "nn", "8"])
    ctl = None
    try:
        assert pub.stdout.readline().strip() == "ready"
        ctl = _popen(["ip", "netns", "exec", ns_c, *CLI, "controller", "--no-sim", "--connect", ep,
                      "--cell", "nn", "--duration", "5", "--summary", summary])
        cut_at = [0.0]

        def cut() -> None:  # after 3 s of following, pull the cable
            time.sleep(3.0)
            subprocess.run(["ip", "-n", ns_p, "link", "set", dev_p, "down"], check=True)
            cut_at[0] = time.time()

        th = threading.Thread(target=cut)
        th.start()
        _, err = ctl.communicate(timeout=60)
        th.join()
        assert ctl.returncode == 0, err[-2000:]
    finally:
        for p in (pub, ctl):
            if p is not None:
                p.kill()
                p.wait(timeout=10)
    data = json.loads(open(summary).read())
    assert data["hand_states"] > 30  # HandStates crossed the veth pair
    log = data["status_log"]
    engaged = [e for e in log if e["engaged"]]
    stale = [e for e in log if e["status"] == "stale_input"]
    assert engaged, log
    assert stale and stale[0]["t_s"] > engaged[0]["t_s"], log
    assert not log[-1]["engaged"] and log[-1]["status"] == "stale_input"
    # the stop came within the stale timeout (+ one frame period) after the cut
    assert stale[0]["t_s"] - cut_at[0] < 0.15 + 0.05 + 0.05, (stale[0]["t_s"], cut_at[0])


def test_record_and_replay_commands_round_trip_a_session(tmp_path):
    port, port2 = free_tcp_port(), free_tcp_port()
    ep, ep2 = f"tcp/127.0.0.1:{port}", f"tcp/127.0.0.1:{port2}"
    rec_file = tmp_path / "session.mcap"
    pub = _popen([sys.executable, "-c", PALMS, "peer", ep, "rc", "1.5"])
    rec = None
    try:
        assert pub.stdout.readline().strip() == "ready"
        rec = _popen(CLI + ["record", "--out", str(rec_file), "--duration", "4", "--connect", ep,
                            "--cell", "rc"])
        out, _ = pub.communicate(timeout=60)
        sent = int(out.split()[-1])
        rec_out, rec_err = rec.communicate(timeout=60)
        assert rec.returncode == 0, rec_err
        records = json.loads(rec_out.splitlines()[-1])["records"]
        assert records["HandState"] == sent
        assert records["view"] == sent  # each HandState redraws the hands for Foxglove
        got: list[int] = []
        inbox = Inbox(HandState)
        with Node("controller", TransportConfig(listen=[ep2], cell="rc")) as node:
            node.subscribe(node.keys.hand("right"), inbox, lambda _k, m: got.append(m.seq))
            r = subprocess.run(CLI + ["replay", str(rec_file), "--rate", "max", "--connect", ep2,
                                      "--cell", "rc"], cwd=ROOT, env=ENV, capture_output=True,
                               text=True, timeout=60)
            assert r.returncode == 0, r.stderr
            deadline = time.monotonic() + 5
            while len(got) < sent and time.monotonic() < deadline:
                time.sleep(0.01)
        assert got == list(range(1, sent + 1))
    finally:
        for p in (pub, rec):
            if p is not None:
                p.kill()
                p.wait(timeout=10)


def test_replay_of_a_missing_or_damaged_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"garbage" * 10)
    for path in (tmp_path / "none.mcap", bad):
        r = subprocess.run(CLI + ["replay", str(path), "--wait", "0"], cwd=ROOT, env=ENV,
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2
        assert str(path) in r.stderr and "Traceback" not in r.stderr


def test_controller_stops_when_perception_is_killed_and_waits_for_a_fresh_palm():
    from robot.node import ControllerNode

    port = free_tcp_port()
    ep = f"tcp/127.0.0.1:{port}"
    pub = _popen([sys.executable, "-c", PALMS, "peer", ep, "kp", "30"])
    try:
        assert pub.stdout.readline().strip() == "ready"
        with ControllerNode(transport=TransportConfig(connect=[ep], cell="kp")) as node:
            stop = threading.Event()
            th = threading.Thread(target=node.run_realtime, args=(6.0, stop))
            th.start()
            deadline = time.monotonic() + 10
            while not node.policy.engaged and time.monotonic() < deadline:
                time.sleep(0.01)
            assert node.policy.engaged, node.status_log
            time.sleep(1.0)
            killed_ns = time.time_ns()
            pub.kill()
            time.sleep(1.0)
            stop.set()
            th.join(timeout=10)
    finally:
        pub.kill()
        pub.wait(timeout=10)
    after = [(t, s, e) for t, s, e in node.status_log if t >= killed_ns]
    assert after and after[0][1] == "stale_input" and not after[0][2], node.status_log
    print("stopped by", node.policy.reason, (after[0][0] - killed_ns) / 1e6, "ms after SIGKILL")
    assert node.policy.reason in ("perception_lost", "stale_input")
    assert not node.policy.engaged
    assert after[0][0] - killed_ns < 200_000_000  # liveliness (ms) or the 150 ms stale timeout
    assert node.latency_ns and max(node.latency_ns) < 1_000_000_000
