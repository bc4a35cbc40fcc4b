"""`gesturearm teleop --realtime`: perception and controller as separate processes over Zenoh.

The perception node runs as a child process (`gesturearm perception --publish
--realtime`, the scripted session at 30 Hz on the wall clock, stamps = capture
time). The controller node ticks at 1 kHz in this process with PyBullet. At
the scripted perception restart the child is killed (SIGKILL) and a new one
started where the script resumes, so the controller sees a real liveliness
loss and a seq that starts again. Latency = joint command applied minus the
capture stamp of the HandState it came from (one machine, one clock).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from bridge.transport import TransportConfig, free_tcp_port
from robot.node import ControllerNode
from robot.sim import SimWorld
from scenarios.cellview import open_controller_views
from scenarios.paths import PROJECT_ROOT
from scenarios.teleop import script


def _spawn_perception(port: int, start_s: float, duration_s: float, model: str) -> subprocess.Popen:
    frames = max(1, int(duration_s * 30))
    cmd = [sys.executable, "-m", "scenarios.cli", "perception", "--publish", "--realtime",
           "--source", "synthetic:teleop", "--start-s", f"{start_s}", "--frames", str(frames),
           "--posture-model", model, "--listen", f"tcp/127.0.0.1:{port}", "--cell", "teleop",
           "--wait-subscriber", "10"]
    return subprocess.Popen(cmd, cwd=PROJECT_ROOT, env={**os.environ, "PYTHONPATH": str(PROJECT_ROOT)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def run_realtime(out_dir: Path, duration_s: float = script.DURATION_S, run_cfg=None, mcap: bool = False,
                 foxglove_port: int | None = None) -> dict:
    """A wall-clock session; returns and writes metrics (latency, stops, statuses, limits).

    `mcap` / `foxglove_port`: the messages on the wire and the arm's views, recorded into
    teleop.mcap / served live (the depth images stay in the perception process: its own
    `--foxglove` shows them).
    """
    from perception.training.defaults import (
        default_candidate_model,
        default_centre_model,
        default_five_state_model,
        default_posture_model,
        posture_model_path,
    )
    from scenarios.teleop.metrics import stop_times

    out_dir.mkdir(parents=True, exist_ok=True)
    default_posture_model()  # trained and cached once, before the clock starts
    default_five_state_model()
    default_centre_model()  # the perception process loads it from the cache or the shipped file
    default_candidate_model()
    model = str(posture_model_path())
    port = free_tcp_port()
    down0, down1 = script.PERCEPTION_DOWN
    # frames for the whole session: it is killed mid-stream at down0, as a crash would
    first = _spawn_perception(port, 0.0, duration_s, model)
    world = SimWorld()
    from scenarios.teleop.config import TeleopRunConfig, controller_node_config

    cfg = controller_node_config(run_cfg or TeleopRunConfig())
    transport = TransportConfig(connect=[f"tcp/127.0.0.1:{port}"], cell="teleop")
    procs = [first]
    sinks: list = []
    try:
        with ControllerNode(cfg, transport=transport, world=world) as node:
            _view, sinks = open_controller_views(node, str(out_dir / "teleop.mcap") if mcap else None,
                                                 foxglove_port)
            # the clock starts with perception's frames: it says so once this node has
            # subscribed, after its own start-up (imports, models), which takes seconds
            first.stdout.readline()  # "perception publishing"
            stop = threading.Event()
            th = threading.Thread(target=node.run_realtime, args=(duration_s + 1.0, stop))
            t0 = time.monotonic()
            th.start()
            killed_at = None
            if duration_s > down0:
                while time.monotonic() - t0 < down0 and first.poll() is None:
                    time.sleep(0.01)
                first.send_signal(signal.SIGKILL)
                killed_at = time.time_ns()
                time.sleep(max(0.0, down1 - (time.monotonic() - t0)))
                procs.append(_spawn_perception(port, down1, duration_s - down1, model))
            th.join()
    finally:
        for sink in sinks:
            sink.close()
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=10)
        world.close()
    lat = np.array(node.latency_ns) / 1e6
    T = np.array([r.t_ns for r in node.ticks_log]) / 1e9
    DQ = np.array([r.dq for r in node.ticks_log])
    engaged = np.array([r.engaged for r in node.ticks_log])
    t_start = T[0] if len(T) else 0.0
    restart = None
    if killed_at is not None:
        after = [(t, s) for t, s, _ in node.status_log if t >= killed_at]
        restart = {"stopped_after_ms": round((after[0][0] - killed_at) / 1e6, 2) if after else None,
                   "status": after[0][1] if after else None,
                   "reengaged": any(e for t, _, e in node.status_log if t > killed_at)}
    metrics = {
        "mode": "realtime", "duration_s": duration_s,
        "latency_ms": {"p50": round(float(np.median(lat)), 2), "p99": round(float(np.percentile(lat, 99)), 2),
                       "max": round(float(lat.max()), 2), "n": int(lat.size)} if lat.size else None,
        "hand_states": node.hand_inbox.accepted, "dropped": dict(node.hand_inbox.dropped),
        "gesture_states": node.gesture_inbox.accepted,
        "gesture_dropped": dict(node.gesture_inbox.dropped),
        "gesture_moves": [{"t_s": round(t / 1e9 - t_start, 3), "action": a, "reason": why,
                           "goal": None if p is None else [round(float(v), 3) for v in p]}
                          for t, a, why, p, _clamped, _ok in node.moves],
        "superseded": node.superseded, "stop_time_ms": stop_times(T, DQ, engaged),
        "perception_restart": restart,
        "status_log": [{"t_s": round(t / 1e9 - t_start, 3), "status": s, "engaged": e}
                       for t, s, e in node.status_log],
    }
    (out_dir / "metrics_realtime.json").write_text(json.dumps(metrics, indent=2))
    _merge_latency(out_dir / "metrics.json", metrics["latency_ms"])
    _latency_plot(out_dir / "latency.png", lat)
    return metrics


def _merge_latency(path: Path, latency: dict | None) -> None:
    """metrics.json (the lockstep run's, if there is one) gets this run's latency."""
    try:
        m = json.loads(path.read_text()) if path.is_file() else {}
    except (OSError, ValueError):
        m = {}
    m["latency_ms"] = latency
    m["latency_from"] = "gesturearm teleop --realtime (metrics_realtime.json)"
    path.write_text(json.dumps(m, indent=2))


def _latency_plot(path: Path, lat: np.ndarray) -> None:
    if not lat.size:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.hist(lat, bins=60, color="tab:blue")
    ax.axvline(np.percentile(lat, 99), color="r", ls="--", lw=1, label=f"p99 {np.percentile(lat, 99):.1f} ms")
    ax.axvline(np.median(lat), color="k", ls=":", lw=1, label=f"p50 {np.median(lat):.1f} ms")
    ax.set_xlabel("camera capture -> joint command [ms]")
    ax.set_ylabel("HandStates")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main_realtime(args) -> int:
    """`gesturearm teleop --realtime`: separate processes over Zenoh."""
    from scenarios.teleop.config import TeleopRunConfig

    cfg = TeleopRunConfig.from_toml(Path(args.config)) if args.config else TeleopRunConfig()
    duration = float(args.duration) if args.duration else cfg.duration_s
    m = run_realtime(Path(args.out), duration, cfg, mcap=args.mcap, foxglove_port=args.foxglove)
    print(json.dumps({k: m[k] for k in ("latency_ms", "stop_time_ms", "perception_restart",
                                        "hand_states", "dropped", "gesture_states",
                                        "gesture_moves")}, indent=1))
    return 0
