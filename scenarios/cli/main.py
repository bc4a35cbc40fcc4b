"""The `gesturearm` command line: one subcommand per job; `gesturearm CMD --help` for each."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bridge.errors import GesturearmError


def _robot_demo(args: argparse.Namespace) -> int:
    from scenarios.robot_demo import DemoConfig, run

    cfg = DemoConfig(eight_periods=args.periods)
    metrics = run(Path(args.out), cfg, plot=not args.no_plot)
    print(json.dumps({k: metrics[k] for k in ("tracking_rms_mm", "limit_violations", "pick_place")},
                     indent=2))
    print(f"wrote {args.out}/metrics.json" + ("" if args.no_plot else f" and {args.out}/tracking.png"))
    violations = sum(metrics["limit_violations"].values())
    return 0 if violations == 0 and metrics["pick_place"]["success"] else 1


def _bench(args: argparse.Namespace) -> int:
    if args.what == "robot":
        from scenarios.bench.robot import main

        main(Path(args.json), n=args.n, seed=args.seed)
    elif args.what == "bridge":
        from scenarios.bench.bridge import main as bridge_main

        bridge_main(Path(args.json), quick=args.quick)
    else:
        raise GesturearmError(f"unknown benchmark '{args.what}'; available: robot, bridge")
    print(f"wrote {args.json} and {Path(args.json).with_suffix('.md')}")
    return 0


def _models(args: argparse.Namespace) -> int:
    import os

    from perception.models import store
    from perception.training.defaults import DEFAULT_MODELS, cache_dir, check_names, model_file, warm

    names = args.only.split(",") if args.only else list(DEFAULT_MODELS)
    try:
        check_names(names)
    except ValueError as exc:
        raise GesturearmError(str(exc)) from exc
    if args.into and not args.retrain:
        raise GesturearmError("--into goes with --retrain")
    if args.retrain:
        # train afresh: neither the cache nor the shipped models; the workers inherit this
        if args.into:
            os.environ["GESTUREARM_CACHE"] = str(Path(args.into).resolve())
        os.environ["GESTUREARM_SHIPPED_MODELS"] = "0"
        for name in names:
            for f in store.files(cache_dir() / model_file(name)):
                f.unlink(missing_ok=True)
    done = warm(names, jobs=args.jobs or os.cpu_count() or 1)
    for name, kind in done.items():
        print(f"{name}: {kind} ({model_file(name)}.npz + .json)")
    from perception.training.warm_kernels import compile_kernels as perception_kernels
    from robot.compiled import compile_kernels as robot_kernels

    print("numba kernels: compiling or loading them ...", flush=True)
    print(f"perception kernels: ready in {perception_kernels():.1f} s "
          "(cached in perception/kernels/__pycache__)")
    print(f"control kernels: ready in {robot_kernels():.1f} s (cached in robot/__pycache__)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="gesturearm",
        description="A person's hands, seen by a depth camera, steer a simulated KUKA LBR "
        "iiwa-style arm (perception -> Zenoh -> Pinocchio IK + Ruckig -> PyBullet).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    demo = sub.add_parser(
        "robot-demo", help="the TCP follows a figure-eight, then picks and places a part",
        description="Headless lockstep run at 1 kHz: scripted TCP targets -> IK -> Ruckig -> "
        "PyBullet. Writes metrics.json (tracking RMS error measured in the simulator, peak "
        "joint velocity/acceleration/jerk against their limits, pick-and-place result) and "
        "tracking.png. Exit code 1 if a limit was broken or the part was not placed.",
    )
    demo.add_argument("--out", default="out/robot-demo", help="output folder (default: %(default)s)")
    demo.add_argument("--periods", type=int, default=2, help="figure-eight laps (default: 2)")
    demo.add_argument("--no-plot", action="store_true", help="skip the PNG")
    demo.set_defaults(func=_robot_demo)

    bench = sub.add_parser(
        "bench", help="benchmarks that write JSON and a markdown table",
        description="robot: IK on 1000 tracking targets (1 cm / 5 deg away) and 1000 far "
        "targets from random starts, against pybullet.calculateInverseKinematics on the same "
        "targets; Ruckig update and control tick time (median and p99). "
        "bridge: one-way HandState latency between two processes on loopback at 30 Hz and "
        "1 kHz, throughput, encode+decode time, liveliness loss after SIGKILL.",
    )
    bench.add_argument("what", choices=["robot", "bridge"], help="which benchmark")
    bench.add_argument("--json", required=True, help="output JSON file (a .md table is written beside)")
    bench.add_argument("--n", type=int, default=1000, help="targets per IK case (default: 1000)")
    bench.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    bench.add_argument("--quick", action="store_true", help="bridge: fewer messages (smoke run)")
    bench.set_defaults(func=_bench)

    models = sub.add_parser(
        "models", help="train the default models into the cache (or check they are there)",
        description="The commands that need the default posture, five-state and assembly "
        "models find them in $GESTUREARM_CACHE (default ~/.cache/gesturearm), or else among "
        "the ones shipped in perception/models/, or else train them on synthetic data "
        "(minutes) and cache them. This loads them, training the missing ones now, in "
        "parallel; processes that need a model being trained wait for it. --retrain makes "
        "them afresh (`--retrain --into perception/models` remakes the shipped ones). Then "
        "it compiles the tracker's and the control tick's numba kernels (~40 s once; cached "
        "beside the code).",
    )
    models.add_argument("--retrain", action="store_true",
                        help="train afresh, ignoring the cached and the shipped models")
    models.add_argument("--into", default="",
                        help="with --retrain: write the models to this folder instead of the cache")
    models.add_argument("--only", default="",
                        help="comma-separated subset of posture,centre,candidates,assembly,five-state "
                             "(default: all)")
    models.add_argument("--jobs", type=int, default=0,
                        help="processes in parallel (default: one per core)")
    models.set_defaults(func=_models)

    from scenarios.cli.bridge import add_bridge_commands
    from scenarios.cli.command import add_command_command
    from scenarios.cli.interop import add_interop_commands
    from scenarios.cli.secure import add_secure_command

    add_bridge_commands(sub)
    add_interop_commands(sub)
    add_command_command(sub)
    add_secure_command(sub)

    from scenarios.cli.evals import add_eval_train_commands, add_export_command
    from scenarios.cli.gestures import add_gesture_folder_commands
    from scenarios.cli.perception import add_perception_command
    from scenarios.cli.teleop import add_teleop_command

    ev = sub.add_parser("eval", help="evaluations on held-out data (JSON + markdown + PNG)")
    ev_sub = ev.add_subparsers(dest="what", metavar="WHAT", required=True)
    tr = sub.add_parser("train", help="train a model on a folder of labelled data")
    tr_sub = tr.add_subparsers(dest="what", metavar="WHAT", required=True)
    add_perception_command(sub)
    add_eval_train_commands(ev_sub, tr_sub)
    add_export_command(sub)
    add_teleop_command(sub)
    add_gesture_folder_commands(sub, tr_sub)
    from scenarios.cli.assembly import add_assembly_command

    add_assembly_command(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except GesturearmError as exc:
        print(f"gesturearm: error: {exc}", file=sys.stderr)
        return 2
