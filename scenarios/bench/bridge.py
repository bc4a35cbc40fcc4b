"""`gesturearm bench bridge`: one-way latency, throughput, encode/decode, liveliness.

A publisher runs in a child process (loopback, explicit endpoint, peer mode; paced by
sleeping to within 1 ms of each due time and spinning the rest);
the receiver is this process. Latency is receive time minus the send stamp in
the message (one machine, one clock), so it includes encode, Zenoh, decode
and validation. Every loop is bounded in count and time.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from bridge import codec
from bridge.inbox import Inbox
from bridge.messages import HandState, decode, encode
from bridge.transport import Node, TransportConfig, free_tcp_port
from scenarios.bench import interop
from scenarios.paths import PROJECT_ROOT
from scenarios.report import p50_p99, write_results

CHILD = """
import sys, time
from bridge.messages import HandState
from bridge.transport import Node, TransportConfig
port, rate, n, router = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
express = sys.argv[5] == "1"
zconf = sys.argv[6] if len(sys.argv) > 6 and sys.argv[6] else None  # a secure cell's config: TLS
ep = f"{'tls' if zconf else 'tcp'}/127.0.0.1:{port}"
cfg = (TransportConfig(mode="client", connect=[ep], cell="bench") if router == "1"
       else TransportConfig(listen=[ep], cell="bench", zenoh_config=zconf))
with Node("perception" if zconf else "bench_pub", cfg) as node:
    print("ready", flush=True)
    sys.stdin.readline()
    key = node.keys.hand("right")
    node.wait_for_subscriber(key, 20.0)
    period = 1.0 / rate if rate > 0 else 0.0
    t_next = time.perf_counter()
    for i in range(1, n + 1):
        node.publish(key, HandState(time.time_ns(), i, "right", True, (0.5, 0.0, 1.0),
                                    (0.0, 0.0, 0.0, 1.0), "palm", 0.9, 0.9), express=express)
        if period:  # sleep to within 1 ms of the due time, spin the rest (a spinning
            t_next += period  # publisher would take a core from everything else)
            if (wait := t_next - time.perf_counter()) > 0.002:
                time.sleep(wait - 0.001)
            while time.perf_counter() < t_next:
                pass
    print("done", flush=True)
    time.sleep(60)
"""


def _spawn(rate: float, n: int, router_port: int | None = None,
           express: bool = True, zenoh_config: str = "") -> tuple[subprocess.Popen, int]:
    port = router_port or free_tcp_port()
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(port), str(rate), str(n), "1" if router_port else "0",
         "1" if express else "0", zenoh_config],
        cwd=PROJECT_ROOT,
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONPATH": str(PROJECT_ROOT)},
    )
    if proc.stdout.readline().strip() != "ready":
        proc.kill()
        raise RuntimeError("benchmark publisher did not start")
    return proc, port


def _start_router() -> tuple[subprocess.Popen, int]:
    port = free_tcp_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "scenarios.cli", "router", "--listen", f"tcp/127.0.0.1:{port}",
         "--duration", "600"], cwd=PROJECT_ROOT, stdout=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONPATH": str(PROJECT_ROOT)},
    )
    if "listening" not in proc.stdout.readline():
        proc.kill()
        raise RuntimeError("benchmark router did not start")
    return proc, port


def _stream(rate: float, n: int, timeout_s: float, router_port: int | None = None,
            express: bool = True) -> dict:
    """Receive n HandStates published at `rate` Hz (0: as fast as possible).

    With `router_port`, both ends are Zenoh clients of the router there;
    `express=False` lets Zenoh batch (bulk throughput).
    """
    proc, port = _spawn(rate, n, router_port, express)
    return _receive(proc, port, n, timeout_s, router_port)


def _receive(proc: subprocess.Popen, port: int, n: int, timeout_s: float,
             router_port: int | None = None, after: threading.Event | None = None,
             zenoh_config: str = "") -> dict:
    """Start the publisher `proc` and receive its n HandStates (then wait for `after`)."""
    ep = f"{'tls' if zenoh_config else 'tcp'}/127.0.0.1:{port}"
    sub_cfg = (TransportConfig(mode="client", connect=[ep], cell="bench") if router_port
               else TransportConfig(connect=[ep], cell="bench", zenoh_config=zenoh_config or None))
    lat_us: list[float] = []
    times: list[int] = []
    done = threading.Event()
    alive = threading.Event()
    inbox = Inbox(HandState)

    def on_msg(_key, msg):
        now = time.time_ns()
        lat_us.append((now - msg.stamp_ns) / 1e3)
        times.append(now)
        if msg.seq == n:
            done.set()

    try:
        with Node("bench_sub", sub_cfg) as node:
            node.watch_alive("perception" if zenoh_config else "bench_pub",
                             lambda up: alive.set() if up else None)
            node.subscribe(node.keys.hand("right"), inbox, on_msg)
            alive.wait(10.0)
            time.sleep(0.2)  # let the route settle before the first sample
            proc.stdin.write("go\n")
            proc.stdin.flush()
            done.wait(timeout_s)
            if after is not None:
                after.wait(10.0)
    finally:
        proc.kill()
        proc.wait(timeout=10)
    lat = np.array(lat_us[len(lat_us) // 20:]) if lat_us else np.array([np.nan])  # drop warm-up
    span_s = (times[-1] - times[0]) / 1e9 if len(times) > 1 else float("nan")
    return {
        "received": len(lat_us), "sent": n,
        "latency_us": p50_p99(lat),
        "msgs_per_s": round(len(times) / span_s, 0) if math.isfinite(span_s) and span_s > 0 else None,
    }


def _timed(fn, arg, n: int) -> dict:
    t = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn(arg)
        t[i] = time.perf_counter() - t0
    return p50_p99(t * 1e6)


def _with_top_level(res: dict) -> dict:
    res["mqtt_latency_us"] = res["mqtt"].get("mqtt_latency_us")
    return res


def _tls(n30: int, n1k: int) -> dict:
    """HandState latency over mutual TLS with access control (a `secure init` cell, the
    perception role to the controller role), beside plain TCP measured just before.
    """
    import json
    import tempfile

    from bridge.secure import init_secure

    with tempfile.TemporaryDirectory() as tmp:
        init_secure(Path(tmp) / "cell", "bench")
        confs = {}
        for role in ("perception", "controller"):  # with the low-latency transport, as the TCP runs
            c = json.loads((Path(tmp) / "cell" / f"{role}.json5").read_text())
            c["transport"]["unicast"] = {"lowlatency": True, "qos": {"enabled": False}}
            confs[role] = Path(tmp) / f"{role}.json5"
            confs[role].write_text(json.dumps(c))
        out = {}
        for rate, n, name in ((30.0, n30, "hand_state_30hz"), (1000.0, n1k, "hand_state_1khz")):
            proc, port = _spawn(rate, n, zenoh_config=str(confs["perception"]))
            r = _receive(proc, port, n, 30.0, zenoh_config=str(confs["controller"]))
            out[name] = r["latency_us"]
            out[f"received_{name}"] = [r["received"], n]
    out["transport"] = "tls/127.0.0.1, mutual TLS (EC P-256), access control on, low-latency transport"
    return out


def _median_run(results: list[dict]) -> dict:
    """The run with the median throughput, and every run's throughput."""
    ok = sorted((r for r in results if r["msgs_per_s"]), key=lambda r: r["msgs_per_s"])
    best = dict(ok[len(ok) // 2] if ok else results[0])
    best["runs"] = [r["msgs_per_s"] for r in results]
    return best


def _encode_decode(n: int) -> dict:
    """The wire's costs per HandState [us]: the codec the nodes use (encode unchecked at
    the sender, decode validated at the receiver) beside the reference, checked both ways.
    """
    msg = HandState(time.time_ns(), 1, "right", True, (0.5, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0),
                    "palm", 0.9, 0.9)
    payload = encode(msg)
    return {"encode": _timed(codec.encode, msg, n), "decode_validate": _timed(codec.decode, payload, n),
            "reference_encode_checked": _timed(encode, msg, n),
            "reference_decode_validate": _timed(decode, payload, n)}


def _liveliness(trials: int) -> dict:
    """Time from SIGKILL of a peer to its liveliness token going away here."""
    out = []
    for _ in range(trials):
        proc, port = _spawn(1.0, 1)
        up, gone = threading.Event(), threading.Event()
        with Node("bench_watch", TransportConfig(connect=[f"tcp/127.0.0.1:{port}"], cell="bench")) as node:
            node.watch_alive("bench_pub", lambda alive: (up if alive else gone).set())
            if not up.wait(10.0):
                proc.kill()
                continue
            t0 = time.perf_counter()
            proc.send_signal(signal.SIGKILL)
            if gone.wait(10.0):
                out.append((time.perf_counter() - t0) * 1e3)
        proc.wait(timeout=10)
    arr = np.array(out) if out else np.array([np.nan])
    return {"p50": round(float(np.median(arr)), 2), "max": round(float(arr.max()), 2),
            "trials": len(out)}


def run(quick: bool = False) -> dict:
    """All bridge benchmarks."""
    n30, n1k, nmax = (60, 1000, 20000) if quick else (300, 5000, 100000)
    r30 = _stream(30.0, n30, 30.0)
    r1k = _stream(1000.0, n1k, 30.0)
    tls = _tls(n30, n1k)  # side by side with the TCP runs just above
    runs = 1 if quick else 3  # the VM's speed wanders: the median of three runs each
    rmax = _median_run([_stream(0.0, nmax, 60.0) for _ in range(runs)])
    rbulk = _median_run([_stream(0.0, nmax, 60.0, express=False) for _ in range(runs)])
    router, rport = _start_router()
    try:
        rr30 = _stream(30.0, n30, 30.0, rport)
        rr1k = _stream(1000.0, n1k, 30.0, rport)
    finally:
        router.kill()
        router.wait(timeout=10)
    return _with_top_level({
        "transport": "peer to peer, tcp/127.0.0.1, express publishers, separate processes",
        "latency_us": {"hand_state_30hz": r30["latency_us"], "hand_state_1khz": r1k["latency_us"]},
        "received": {"30hz": [r30["received"], n30], "1khz": [r1k["received"], n1k],
                     "max_rate": [rmax["received"], nmax],
                     "max_rate_batched": [rbulk["received"], nmax]},
        "throughput_msgs_per_s": rbulk["msgs_per_s"],
        "throughput_runs_msgs_per_s": {"batched": rbulk["runs"], "express": rmax["runs"]},
        "throughput_note": "batched publisher (express=False), as Zenoh's own throughput "
                           "benchmark; every sample decoded and validated by the receiver; "
                           "median of the runs",
        "throughput_express_msgs_per_s": rmax["msgs_per_s"],
        "latency_us_at_max_rate": rmax["latency_us"],
        "encode_decode_us": _encode_decode(2000 if quick else 20000),
        "liveliness_detect_ms": _liveliness(2 if quick else 5),
        "mqtt": interop.mqtt_latency(_spawn, lambda proc, port, n, done: _receive(
            proc, port, n, 30.0, after=done), 100 if quick else 500),
        "cdr_encode_us": interop.cdr_encode_us(2000 if quick else 20000),
        "tls_latency_us": tls,
        "mqtt_latency_us": None,  # filled below from "mqtt" (None: no broker here)
        "router_latency_us": {"hand_state_30hz": rr30["latency_us"],
                              "hand_state_1khz": rr1k["latency_us"],
                              "received": {"30hz": [rr30["received"], n30],
                                           "1khz": [rr1k["received"], n1k]},
                              "transport": "both ends Zenoh clients of `gesturearm router`"},
    })


def _mqtt_rows(m: dict) -> list[str]:
    if "skipped" in m:
        return [f"| MQTT latency through a local broker | {m['skipped']} | |"]
    return [_row(f"MQTT latency through a local broker ({m['broker']}), 100 Hz [us]", m["mqtt_latency_us"]),
            _row("Zenoh latency at 100 Hz beside it [us]", m["zenoh_latency_us_beside"])]


def _sum(a: dict, b: dict) -> dict:
    return {"p50": round(a["p50"] + b["p50"], 2), "p99": round(a["p99"] + b["p99"], 2)}


def _row(name: str, stats: dict, last: str = "p99") -> str:
    return f"| {name} | {stats['p50']} | {stats[last]} |"


def markdown(res: dict) -> str:
    """A short table of the results."""
    lat, rl = res["latency_us"], res["router_latency_us"]
    return "\n".join([
        "| bridge (HandState, two processes, loopback) | p50 | p99 / max |",
        "| --- | --- | --- |",
        _row("one-way latency at 30 Hz [us]", lat["hand_state_30hz"]),
        _row("one-way latency at 1 kHz [us]", lat["hand_state_1khz"]),
        _row("over mutual TLS + access control, 30 Hz [us]", res["tls_latency_us"]["hand_state_30hz"]),
        _row("over mutual TLS + access control, 1 kHz [us]", res["tls_latency_us"]["hand_state_1khz"]),
        _row("encode at the sender [us]", res["encode_decode_us"]["encode"]),
        _row("decode + validate at the receiver [us]", res["encode_decode_us"]["decode_validate"]),
        _row("reference: encode checked + decode validated [us]",
             _sum(res["encode_decode_us"]["reference_encode_checked"],
                  res["encode_decode_us"]["reference_decode_validate"])),
        _row("liveliness loss after SIGKILL [ms]", res["liveliness_detect_ms"], "max"),
        _row("via router at 30 Hz [us]", rl["hand_state_30hz"]),
        _row("via router at 1 kHz [us]", rl["hand_state_1khz"]),
        *_mqtt_rows(res["mqtt"]),
        _row("ROS 2 CDR encode, PoseStamped [us]", res["cdr_encode_us"]),
        f"| throughput, batched [msg/s] (median; runs) | {res['throughput_msgs_per_s']} | "
        f"{res['throughput_runs_msgs_per_s']['batched']} |",
        f"| throughput, express (latency path) [msg/s] | {res['throughput_express_msgs_per_s']} | "
        f"{res['throughput_runs_msgs_per_s']['express']} |",
    ]) + "\n"


def main(json_path: Path, quick: bool = False) -> dict:
    """Run, write JSON and a markdown table beside it, print the table."""
    res = run(quick)
    write_results(json_path, res, markdown(res), page=None if quick else "bench-bridge")
    return res
