"""Zenoh transport between separate processes on loopback: pub/sub, validation, liveliness."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from bridge.inbox import Inbox
from bridge.keys import Keys
from bridge.messages import HandState
from bridge.transport import Node, TransportConfig, TransportError, free_tcp_port
from tests.conftest import ROOT as PROJECT_ROOT

pytestmark = pytest.mark.serial  # processes and links timed on the wall clock

ROOT = str(PROJECT_ROOT)

PUBLISHER = """
import sys, time
from bridge.messages import HandState
from bridge.transport import Node, TransportConfig
port, n, cell = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
with Node("perception", TransportConfig(listen=[f"tcp/127.0.0.1:{port}"], cell=cell)) as node:
    print("ready", flush=True)
    sys.stdin.readline()  # wait until the subscriber is connected
    key = node.keys.hand("right")
    assert node.wait_for_subscriber(key, 20.0), "no subscriber"
    node.put_raw(key, b"not json at all")  # one bad sample: must be dropped, not crash
    for i in range(1, n + 1):
        node.publish(key, HandState(time.time_ns(), i, "right", True, (0.5, 0.0, 1.0)))
        time.sleep(0.001)
    print("done", flush=True)
    time.sleep(30)  # stay alive until killed
"""


def _wait(pred, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.005)
    return pred()


@pytest.fixture()
def publisher():
    port = free_tcp_port()
    proc = subprocess.Popen(
        [sys.executable, "-c", PUBLISHER, str(port), "200", "t1"], cwd=ROOT,
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONPATH": ROOT},
    )
    try:
        assert proc.stdout.readline().strip() == "ready"
        yield port, proc
    finally:
        proc.kill()
        proc.wait(timeout=10)


def test_two_processes_exchange_validated_hand_states_and_liveliness_after_sigkill(publisher):
    port, proc = publisher
    inbox = Inbox(HandState)
    alive_events: list[tuple[bool, float]] = []
    got = threading.Event()
    seqs: list[int] = []
    with Node("controller", TransportConfig(connect=[f"tcp/127.0.0.1:{port}"], cell="t1")) as node:
        node.watch_alive("perception", lambda up: alive_events.append((up, time.monotonic())))
        node.subscribe(node.keys.hand("right"), inbox,
                       lambda k, m: (seqs.append(m.seq), got.set() if m.seq == 200 else None))
        assert _wait(lambda: any(up for up, _ in alive_events), 10.0), "perception never seen alive"
        proc.stdin.write("go\n")
        proc.stdin.flush()
        assert got.wait(15.0), f"only {inbox.accepted} of 200 HandStates arrived"
        missing = sorted(set(range(1, 201)) - set(seqs))
        assert inbox.accepted == 200, f"missing seq {missing}, dropped {dict(inbox.dropped)}"
        assert inbox.dropped["not_json"] == 1
        assert inbox.latest(node.keys.hand("right")).seq == 200
        t_kill = time.monotonic()
        proc.send_signal(signal.SIGKILL)
        assert _wait(lambda: any(not up for up, _ in alive_events), 10.0), "death not noticed"
        t_dead = next(t for up, t in alive_events if not up)
        assert t_dead >= t_kill  # noticed after the kill, never before


def test_bad_transport_settings_raise_clear_errors(tmp_path):
    with pytest.raises(TransportError, match="mode"):
        TransportConfig(mode="banana").to_zenoh()
    with pytest.raises(TransportError, match="cannot read zenoh config"):
        TransportConfig(zenoh_config=tmp_path / "missing.json5").to_zenoh()
    with pytest.raises(Exception, match="cell name"):
        Keys("a/b")


def test_bench_bridge_quick_run_writes_every_key(tmp_path):
    from scenarios.bench.bridge import main

    res = main(tmp_path / "bridge.json", quick=True)
    assert (tmp_path / "bridge.json").exists() and (tmp_path / "bridge.md").exists()
    assert set(res["latency_us"]) == {"hand_state_30hz", "hand_state_1khz"}
    assert res["received"]["30hz"][0] == res["received"]["30hz"][1]  # nothing lost at 30 Hz
    assert res["liveliness_detect_ms"]["trials"] >= 1
    assert res["throughput_msgs_per_s"] > 0
    # through the broker, every HandState the bridge forwarded arrived as valid protobuf
    assert res["mqtt"]["received"][0] == res["mqtt"]["received"][1]
    assert res["cdr_encode_us"]["p50"] > 0
    tls = res["tls_latency_us"]  # a secure cell's perception and controller roles, mutual TLS
    assert tls["received_hand_state_30hz"][0] == tls["received_hand_state_30hz"][1]


def test_a_json5_zenoh_config_file_is_applied_and_a_bad_one_is_named(tmp_path):
    port = free_tcp_port()
    conf = tmp_path / "zenoh.json5"
    conf.write_text(
        "// a user's file: listen here, no multicast\n"
        f'{{ mode: "peer", listen: {{ endpoints: ["tcp/127.0.0.1:{port}"] }},\n'
        "  scouting: { multicast: { enabled: false } } }\n"
    )
    got = threading.Event()
    inbox = Inbox(HandState)
    with Node("perception", TransportConfig(zenoh_config=conf, cell="zc")) as pub, \
            Node("controller", TransportConfig(connect=[f"tcp/127.0.0.1:{port}"], cell="zc")) as sub:
        sub.subscribe(sub.keys.hand("left"), inbox, lambda _k, _m: got.set())
        assert pub.wait_for_subscriber(pub.keys.hand("left"), 10.0)
        pub.publish(pub.keys.hand("left"), HandState(1, 1, "left", False))
        assert got.wait(5.0)
    bad = tmp_path / "broken.json5"
    bad.write_text("{ mode: ")
    with pytest.raises(TransportError, match="broken.json5"):
        TransportConfig(zenoh_config=bad).to_zenoh()
