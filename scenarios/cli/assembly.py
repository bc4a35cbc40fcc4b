"""`gesturearm assembly`: the assembly-anticipation scenario from the command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bridge.transport import add_transport_args


def _assembly(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from bridge.errors import GesturearmError
    from perception.training.defaults import default_assembly_model
    from scenarios.assembly.report import compare, gantt, run_metrics, write_report
    from scenarios.assembly.scenario import AssemblyConfig, run

    if args.cycles < 1:
        raise GesturearmError(f"--cycles must be at least 1, got {args.cycles}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    clf = default_assembly_model()
    node = None
    if args.publish:
        from bridge.transport import Node, transport_from_args

        node = Node("assembly", transport_from_args(args))
    policies = ["anticipative", "reactive"] if args.policy == "both" else [args.policy]
    cfgs = {pol: AssemblyConfig(cycles=args.cycles, policy=pol, deviations=not args.no_deviations,
                                seed=args.seed, staged=not args.empty_start,
                                transport="zenoh" if args.zenoh else "direct")
            for pol in policies}
    jobs = max(1, min(args.jobs, len(policies))) if node is None else 1
    results, metrics = {}, {}
    if jobs > 1:
        # one process per policy (the runs share nothing but the classifier they are given)
        from concurrent.futures import ProcessPoolExecutor

        print(f"running {', '.join(policies)} in {jobs} processes ...", file=sys.stderr)
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = {pol: pool.submit(run, cfg, clf) for pol, cfg in cfgs.items()}
            for pol in policies:
                results[pol] = futures[pol].result()
                print(f"{pol}: {results[pol].duration_s:.0f} sim s in {results[pol].wall_s:.0f} s",
                      file=sys.stderr)
    for pol in policies:
        if pol not in results:
            with tqdm(desc=pol, unit=" sim s", file=sys.stderr, bar_format="{desc}: {n:.0f} sim s "
                      "[{elapsed}, {rate_fmt}]") as bar:
                def progress(t: float, bar=bar) -> None:
                    bar.n = t
                    bar.refresh() if int(t * 15) % 30 == 0 else None

                results[pol] = run(cfgs[pol], clf, progress,
                                   (lambda m: node.publish(node.keys.cell_state, m))
                                   if node is not None else None)
        res = results[pol]
        _write_cell_states(out / f"cell_states_{pol}.jsonl", res.cell_states)
        metrics[pol] = run_metrics(res)
    if node is not None:
        node.close()
    cmp = compare(metrics)
    gantt(out / "gantt.png", results)
    command = " ".join(["gesturearm assembly", f"--cycles {args.cycles}", f"--policy {args.policy}"]
                       + (["--no-deviations"] if args.no_deviations else [])
                       + (["--empty-start"] if args.empty_start else [])
                       + (["--zenoh"] if args.zenoh else []))
    write_report(out, metrics, cmp, command)
    print((out / "report.md").read_text())
    print(f"wrote {out}/metrics.json, report.md, gantt.png, cell_states_*.jsonl")
    bad = any(m["timed_out"] or m["min_hand_robot_distance_m"] <= 0
              or sum(m["limit_violations"].values()) for m in metrics.values())
    return 1 if bad else 0


def _write_cell_states(path: Path, states: list) -> None:
    """One JSON line per CellState (the wire form), for people and tools to read back."""
    from bridge.messages import encode

    with open(path, "wb") as f:
        for m in states:
            f.write(encode(m) + b"\n")


def add_assembly_command(sub) -> None:
    """Add `gesturearm assembly` to the CLI."""
    p = sub.add_parser(
        "assembly", help="collaborative assembly: the robot hands over parts before it is asked",
        description="Lockstep run of the motor-hose assembly cell: synthetic operators (speed "
        "+-40 %) seen by a top-view depth camera (15 Hz, rendered and tracked), the assembly "
        "recogniser (k-means + HMMs), the state machine over the bridge messages, and the arm "
        "fetching components from the feeder into the handover slots in PyBullet. Every "
        "unusual event (pause, leaving, skipped / repeated / out-of-order step, sloppy "
        "gesture, hand in the robot's path, dropped part) is planned across the cycles. "
        "Writes metrics.json, report.md, gantt.png and cell_states_<policy>.jsonl (every "
        "state change and event of the cell, as the CellStates it publishes with --publish "
        "on gesturearm/<cell>/robot/cell). Exit code 1 on a contact, a limit "
        "violation or a cycle that never ended.",
    )
    p.add_argument("--cycles", type=int, default=3, help="task cycles per policy (default: 3)")
    p.add_argument("--policy", choices=["anticipative", "reactive", "both"], default="both",
                   help="which robot policy (default: both, on the same operators)")
    p.add_argument("--out", default="out/assembly", help="output folder (default: %(default)s)")
    p.add_argument("--no-deviations", action="store_true", help="the operators keep to the script")
    p.add_argument("--empty-start", action="store_true",
                   help="start with empty trays (default: the first two parts are in them, as at "
                        "the start of a shift); the first operator then waits for both")
    p.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    p.add_argument("--jobs", type=int, default=1,
                   help="run the two policies in this many processes at once (default: 1; "
                        "2 halves the wall time on 2 cores; not with --publish)")
    p.add_argument("--zenoh", action="store_true",
                   help="the cell gets the top view's HandStates and AssemblyStep over Zenoh (a "
                        "session per side on loopback, 127.0.0.1; lockstep: each frame's "
                        "messages are waited for); default: handed over through the codec")
    p.add_argument("--publish", action="store_true",
                   help="also publish every CellState over Zenoh (transport flags below)")
    add_transport_args(p)
    p.set_defaults(func=_assembly)
