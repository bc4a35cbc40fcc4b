"""`gesturearm teleop`: the synthetic operator steers the simulated arm."""

from __future__ import annotations

import argparse

from scenarios.cellview import add_view_arguments


def _teleop(args: argparse.Namespace) -> int:
    if args.realtime:
        from scenarios.teleop.realtime import main_realtime

        return main_realtime(args)
    from scenarios.teleop.run import main_lockstep

    return main_lockstep(args)


def add_teleop_command(sub: argparse._SubParsersAction) -> None:
    """`gesturearm teleop`."""
    p = sub.add_parser("teleop", help="a synthetic operator steers the arm (the main demo)",
                       description="Depth camera -> perception -> HandState and GestureState -> "
                       "controller -> PyBullet. Open palm engages (the TCP follows the hand's "
                       "motion since engage, times the scale), fist holds, a lost hand, stale "
                       "input or a perception restart stops the arm smoothly, and only a fresh "
                       "open palm resumes; pointing at the table (while disengaged) moves the "
                       "TCP 15 cm above the pointed spot, hello sends it home. Settings in a "
                       "TOML file: duration_s, fps, resolution, noise_mm, scale, seed, "
                       "filter_min_cutoff_hz, filter_beta, hello_action, engage_frames, "
                       "engage_dwell_m. Lockstep by default (deterministic); --realtime runs "
                       "perception "
                       "and controller as separate processes over Zenoh and measures latency. "
                       "Writes metrics.json, report.md and teleop.png (and teleop.mp4 with --video).")
    p.add_argument("--config", default=None, help="a TOML file with TeleopRunConfig settings")
    p.add_argument("--duration", type=float, default=None, help="seconds (default: the 36 s script)")
    p.add_argument("--out", default="out/teleop", help="output folder (default: %(default)s)")
    p.add_argument("--realtime", action="store_true", help="separate processes, wall clock, Zenoh")
    p.add_argument("--video", action="store_true",
                   help="also write teleop.mp4 (H.264: the depth image with the hands beside the arm)")
    p.add_argument("--mcap", action="store_true",
                   help="also write teleop.mcap: every message as JSON beside Foxglove's own schemas "
                        "(depth image with hands, hands and arm in 3D, the arm's frames); lockstep")
    add_view_arguments(p)
    p.set_defaults(func=_teleop)
