"""Bridge subcommands: `router`, `record`, `replay`, `echo`, `controller`."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from pathlib import Path

from bridge.errors import GesturearmError
from bridge.transport import add_transport_args, transport_from_args
from scenarios.cellview import add_view_arguments, open_controller_views


def stop_event() -> threading.Event:
    """An event set by SIGINT or SIGTERM (a command's clean end)."""
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    return stop


def _router(args: argparse.Namespace) -> int:
    from bridge.router import run_router

    cfg = transport_from_args(args)
    run_router(cfg, args.duration)
    return 0


def _record(args: argparse.Namespace) -> int:
    from bridge.recording import Recorder
    from bridge.transport import Node

    stop = stop_event()
    with Node("recorder", transport_from_args(args)) as node, Recorder(Path(args.out)) as rec:
        if args.no_views:
            rec.attach(node)
        else:  # the messages as received, and Foxglove's views of them beside
            from robot.link_frames import LinkFrames
            from robot.safety import Workspace
            from scenarios.cellview import CellView

            ws = Workspace()
            CellView([rec], node.keys, links=LinkFrames(), workspace=(ws.lo, ws.hi)).attach(node)
            rec.attach(node, messages=False)
        print(f"recording {node.keys.all} to {args.out}"
              + (f" for {args.duration} s" if args.duration else " (Ctrl-C to stop)"), flush=True)
        t_end = None if args.duration is None else time.monotonic() + args.duration
        while not stop.is_set() and (t_end is None or time.monotonic() < t_end):
            stop.wait(0.2 if t_end is None else max(0.0, min(0.2, t_end - time.monotonic())))
    print(json.dumps({"file": args.out, "records": dict(rec.counts)}))
    return 0


def _replay(args: argparse.Namespace) -> int:
    from bridge.recording import read_records, replay
    from bridge.transport import Node

    rate = None if args.rate == "max" else float(args.rate)
    first = next((r for r in read_records(Path(args.file)) if r.schema not in ("", "Liveliness")),
                 None)
    if first is None:
        raise GesturearmError(f"{args.file} holds no message to replay")
    stop = stop_event()
    with Node("replay", transport_from_args(args)) as node:
        if not node.wait_for_subscriber(first.key, args.wait):
            print(f"no subscriber on {first.key} after {args.wait} s; replaying anyway",
                  file=sys.stderr)
        counts = replay(Path(args.file), node, rate, stop)
        time.sleep(0.2)  # let the last samples leave before the session closes
    print(json.dumps({"file": args.file, "published": dict(counts)}))
    return 0


def _echo(args: argparse.Namespace) -> int:
    from bridge.messages import InvalidMessage, decode, to_dict
    from bridge.transport import Node

    stop = stop_event()
    shown = [0]

    def show(key: str, payload: bytes, _t: int) -> None:
        try:
            line = json.dumps({"key": key, **to_dict(decode(payload))})
        except InvalidMessage as exc:
            line = json.dumps({"key": key, "invalid": str(exc), "bytes": len(payload)})
        print(line, flush=True)
        shown[0] += 1
        if args.count and shown[0] >= args.count:
            stop.set()

    with Node("echo", transport_from_args(args)) as node:
        key = args.key if args.key.startswith("gesturearm/") else f"gesturearm/{node.keys.cell}/{args.key}"
        node.subscribe_raw(key, show)
        stop.wait(args.duration)
    return 0


def _controller(args: argparse.Namespace) -> int:
    from robot.node import ControllerNode, ControllerNodeConfig
    from robot.sim import SimWorld
    from robot.teleop import TeleopConfig

    cfg = ControllerNodeConfig(teleop=TeleopConfig(scale=args.scale, side=args.side))
    if args.config:  # the file's settings over the flags' defaults
        from robot.config_file import load_controller_config

        cfg = load_controller_config(Path(args.config), cfg)
    stop = stop_event()
    world = None if args.no_sim else SimWorld()
    try:
        with ControllerNode(cfg, transport=transport_from_args(args), world=world) as node:
            _view, sinks = open_controller_views(node, foxglove_port=args.foxglove)
            print(f"controller running ({'no sim' if world is None else 'PyBullet DIRECT'}), "
                  f"following the {args.side} hand", flush=True)
            try:
                node.run_realtime(args.duration, stop)
            finally:
                for sink in sinks:
                    sink.close()
            summary = {
                "ticks": node.ticks, "hand_states": node.hand_inbox.accepted,
                "dropped": dict(node.hand_inbox.dropped), "superseded": node.superseded,
                "capture_to_command_ms": _ms_summary(node.latency_ns),
                "status_log": [{"t_s": round(t / 1e9, 4), "status": s, "engaged": e}
                               for t, s, e in node.status_log],
            }
    finally:
        if world is not None:
            world.close()
    if args.summary:
        Path(args.summary).parent.mkdir(parents=True, exist_ok=True)
        Path(args.summary).write_text(json.dumps(summary, indent=1))
    print(json.dumps({k: summary[k] for k in ("ticks", "hand_states", "dropped",
                                              "capture_to_command_ms")}))
    return 0


def _ms_summary(ns: list[int]) -> dict:
    import numpy as np

    if not ns:
        return {"n": 0}
    a = np.asarray(ns) / 1e6
    return {"n": int(a.size), "p50": round(float(np.median(a)), 3),
            "p99": round(float(np.percentile(a, 99)), 3), "max": round(float(a.max()), 3)}


def add_bridge_commands(sub: argparse._SubParsersAction) -> None:
    """Register the bridge subcommands on the main parser."""
    p = sub.add_parser("router", help="run a Zenoh router for client-mode nodes",
                       description="A Zenoh router session. Nodes join it with --mode client "
                       "--connect ENDPOINT. Listens on tcp/127.0.0.1:7447 unless --listen is "
                       "given (use tcp/0.0.0.0:7447 to accept other hosts).")
    add_transport_args(p)
    p.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    p.set_defaults(func=_router)

    p = sub.add_parser("record", help="record every gesturearm/<cell>/** message to MCAP",
                       description="Writes each sample as received, with its JSON schema, invalid "
                       "payloads kept on a schemaless channel of their own (<key>/_invalid), the "
                       "liveliness changes of the cell's nodes, and Foxglove's views of the "
                       "messages (gesturearm/<cell>/view/...: hands and arm in 3D, the arm's "
                       "frames), so Foxglove's 3D panel shows the cell.")
    p.add_argument("--out", required=True, help="output .mcap file")
    p.add_argument("--no-views", action="store_true", help="only the messages, no Foxglove views")
    p.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    add_transport_args(p)
    p.set_defaults(func=_record)

    p = sub.add_parser("replay", help="publish a recording again",
                       description="Publishes the recorded payloads on their keys with the "
                       "recorded timing (--rate 1.0), scaled (2.0 = twice as fast) or as fast as "
                       "possible (--rate max), and re-declares the recorded liveliness tokens. "
                       "Invalid payloads go out again on the key they came on; the Foxglove "
                       "views are not replayed (a recorder draws them anew).")
    p.add_argument("file", help="an .mcap file written by `gesturearm record`")
    p.add_argument("--rate", default="1.0", help="1.0 (recorded timing), a factor, or max")
    p.add_argument("--wait", type=float, default=5.0,
                   help="seconds to wait for a subscriber before starting (default: 5)")
    add_transport_args(p)
    p.set_defaults(func=_replay)

    p = sub.add_parser("echo", help="print decoded messages on a key",
                       description="One JSON line per sample; invalid payloads are shown with "
                       "the reason they would be dropped. KEY may be relative to the cell "
                       "(e.g. 'perception/hand/*' or '**').")
    p.add_argument("key", help="key expression, e.g. '**' or gesturearm/default/robot/state")
    p.add_argument("--count", type=int, default=0, help="stop after N samples (0: never)")
    p.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    add_transport_args(p)
    p.set_defaults(func=_echo)

    p = sub.add_parser("controller", help="the controller node (HandStates in, arm out)",
                       description="Follows the hand's motion while an open palm is engaged, "
                       "holds on a fist, stops smoothly on stale input (150 ms) or when the "
                       "perception node's liveliness token goes, and resumes only on a fresh "
                       "open palm. Ticks at 1 kHz on the wall clock; publishes RobotState at "
                       "50 Hz.")
    p.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    p.add_argument("--scale", type=float, default=1.0, help="TCP motion per hand motion")
    p.add_argument("--side", choices=["left", "right"], default="right", help="steering hand")
    p.add_argument("--no-sim", action="store_true", help="no PyBullet world (commands only)")
    p.add_argument("--summary", default=None, help="write a JSON summary (status log) here")
    p.add_argument("--config", default=None, metavar="F.toml",
                   help="safety parameters: [safety] stale_timeout_s, min_singularity_scale, "
                        "[safety.workspace] lo/hi, [safety.singularity] slow/halt, [proximity] slow_m, "
                        "stop_m, arm_radius_m, v_full_mps, [teleop] scale, side (docs/safety.md)")
    add_view_arguments(p, mcap=False)
    add_transport_args(p)
    p.set_defaults(func=_controller)
