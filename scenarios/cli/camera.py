"""`gesturearm export realsense`: a recording of depth frames as a RealSense recording."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from scenarios.cli.progress import progress


def _export_realsense(args: argparse.Namespace) -> int:
    from perception.sources.realsense_write import write_realsense
    from perception.sources.recorded import SR305_CAMERA, RecordedSource

    src = RecordedSource(Path(args.recording), camera=SR305_CAMERA if args.sr305 else None,
                         fps=args.fps)
    if args.frames:
        src.files = src.files[: args.frames]
    unit = args.depth_unit or float(src.camera["depth_unit_m"])
    n = write_realsense(progress(src, "frames", " frame"), Path(args.out), depth_unit_m=unit,
                        fps=src.fps, paced=args.paced)
    if src.skipped:
        print(f"skipped {src.skipped} unreadable frames: {src.errors[:3]}")
    print(json.dumps({"out": args.out, "frames": n, "skipped": src.skipped, "depth_unit_m": unit,
                      "intrinsics": vars(src.intrinsics)}))
    return 0 if n else 1


def add_export_realsense(xs: argparse._SubParsersAction) -> None:
    """`gesturearm export realsense`, under `export`."""
    p = xs.add_parser("realsense", help="a recording as a RealSense .db3 (played by --source realsense:F)",
                      description="Feeds a recording's depth frames (a PNG16 folder with camera.json, "
                      "or an .npz stack) through a librealsense software device and records them with "
                      "the SDK's recorder, as the RealSense Viewer would: a .db3 file that `gesturearm "
                      "perception --source realsense:FILE` and librealsense's own tools play, with the "
                      "recording's intrinsics and depth unit.")
    p.add_argument("--recording", required=True, help="a PNG folder with camera.json, or an .npz")
    p.add_argument("--out", required=True, help="the .db3 file to write")
    p.add_argument("--sr305", action="store_true", help="the folder is an SR305 one of the shared data")
    p.add_argument("--depth-unit", type=float, default=0.0,
                   help="metres per depth count in the file (default: the recording's own)")
    p.add_argument("--fps", type=float, default=30.0, help="rate when the recording has none")
    p.add_argument("--frames", type=int, default=0, help="only the first N frames (0: all)")
    p.add_argument("--paced", action="store_true",
                   help="write at the frames' real spacing, so a real-time playback runs at the "
                        "recorded speed (otherwise the file plays back as fast as it was written)")
    p.set_defaults(func=_export_realsense)

