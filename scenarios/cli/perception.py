"""`gesturearm perception`: the perception node (depth frames in, hands and gestures out)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from bridge.errors import GesturearmError
from bridge.transport import add_transport_args, transport_from_args
from scenarios.cellview import add_view_arguments
from scenarios.cli.evals import add_pixels_argument, load_pixel_model


def _perception(args: argparse.Namespace) -> int:
    import numpy as np

    from perception.draw import draw_result
    from perception.pipeline import Perception, dump_line
    from perception.posture.classifier import PostureClassifier

    frames = _frames(args)
    camera = args.source.startswith("realsense")
    posture = (PostureClassifier.load(Path(args.posture_model)) if args.posture_model else None)
    if posture is None and not args.no_posture:
        from perception.training.defaults import default_posture_model

        posture = default_posture_model()
    centre = None
    if not args.no_centre_model:
        from perception.hands.centre import CentreModel
        from perception.training.defaults import default_centre_model

        centre = (CentreModel.load(Path(args.centre_model)) if args.centre_model
                  else default_centre_model())
    ranker = None
    if not args.no_ranker:
        from perception.hands.candidates import CandidateModel
        from perception.training.defaults import default_candidate_model

        ranker = (CandidateModel.load(Path(args.ranker)) if args.ranker
                  else default_candidate_model())
    per = Perception(posture, centre=centre, ranker=ranker, pixels=load_pixel_model(args.pixels))
    gestures = None  # made on the first frame with a world pose (the arm angles need it)
    node = None
    if args.publish:
        from bridge.transport import Node

        node = Node("perception", transport_from_args(args))
        if args.wait_subscriber:
            node.wait_for_subscriber(node.keys.hand("right"), args.wait_subscriber)
        print("perception publishing", flush=True)
    from bridge.keys import Keys
    from scenarios.cellview import open_views

    keys = node.keys if node is not None else Keys(args.cell)
    view, sinks = open_views(keys, args.mcap, args.foxglove, args.mcap_depth)
    dump = open(args.dump, "w") if args.dump else None  # noqa: SIM115 - closed below
    writer = None
    totals, detected, n = [], 0, 0
    t_start = time.perf_counter()
    try:
        for i, frame in enumerate(frames):
            if args.realtime:
                due = t_start + i / args.fps
                while not camera and (w := due - time.perf_counter()) > 0:
                    time.sleep(w)  # a RealSense source is paced by the camera or the SDK
                frame.stamp_ns = time.time_ns()
            res = per.process(frame)
            totals.append(res.stage_ms["total"])
            n += 1
            detected += any(h.detected for h in res.hands.values())
            view.on_frame(frame, res, frame.stamp_ns)
            if node is not None or view:
                for msg in per.to_hand_states(res, "world" if frame.frame_id != "camera" else "camera"):
                    if node is not None:
                        node.publish(keys.hand(msg.side), msg)
                    view.on_message(keys.hand(msg.side), msg, frame.stamp_ns)
            if gestures is None and not args.no_gestures and frame.frame_id != "camera":
                from perception.gestures.arm_gestures import ArmGestures
                from perception.training.defaults import default_five_state_model

                gestures = ArmGestures(default_five_state_model())
            if gestures is not None and frame.frame_id != "camera":
                t_g = time.perf_counter()
                g = gestures.update(frame, res.head_world, {s: h.p_world if h.detected else None
                                                            for s, h in res.hands.items()})
                totals[-1] += (time.perf_counter() - t_g) * 1e3  # part of perception's cost
                for msg in gestures.messages(g, frame.stamp_ns) if node is not None or view else ():
                    if node is not None:
                        node.publish(keys.gesture(msg.side), msg)
                    view.on_message(keys.gesture(msg.side), msg, frame.stamp_ns)
            if dump is not None:
                dump.write(json.dumps(dump_line(i, res, frame)) + "\n")
            if args.video:
                img = draw_result(frame, res, 2)
                if writer is None:
                    from scenarios.video import H264Writer

                    writer = H264Writer(args.video, args.fps)
                writer.write(img)
    finally:
        if dump is not None:
            dump.close()
        if writer is not None:
            writer.release()
        if node is not None:
            node.close()
        for sink in sinks:
            sink.close()
    skipped = getattr(frames, "skipped", 0)
    summary = {"frames": n, "frames_with_a_hand": detected, "skipped_frames": skipped,
               "dropped_frames": getattr(frames, "dropped", 0),
               "ms_per_frame": {"p50": round(float(np.median(totals)), 2) if totals else None,
                                "p99": round(float(np.percentile(totals, 99)), 2) if totals else None}}
    if getattr(frames, "errors", None):
        summary["errors"] = frames.errors[:5]
    print(json.dumps(summary))
    return 0


def _frames(args: argparse.Namespace):
    kind, _, arg = args.source.partition(":")
    if kind == "recorded":
        from perception.sources.recorded import SR305_CAMERA, RecordedSource

        path = Path(arg)
        cam = None
        if args.sr305 or (path.is_dir() and not (path / "camera.json").exists()
                          and "sr305" in str(path)):
            cam = SR305_CAMERA
        src = RecordedSource(path, camera=cam, fps=args.fps)
        if args.frames:
            src.files = src.files[: args.frames]
        return src
    if kind == "realsense":
        from perception.sources.realsense import RealSenseSource

        return RealSenseSource(arg, fps=args.fps, realtime=args.realtime,
                               T_world_camera=_camera_pose(args.camera_pose),
                               max_frames=args.frames)
    if kind == "synthetic" and arg in ("teleop", ""):
        return _synthetic_teleop(args)
    raise GesturearmError("--source must be synthetic:teleop, recorded:DIR, realsense, "
                          f"realsense:SERIAL or realsense:FILE.db3, got {args.source!r}")


def _camera_pose(path: str | None):
    """T_world_camera from a JSON file {"T_world_camera": 4x4}, or None."""
    if not path:
        return None
    import numpy as np

    try:
        T = np.asarray(json.loads(Path(path).read_text())["T_world_camera"], dtype=float)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise GesturearmError(f"--camera-pose {path}: need a JSON file with 'T_world_camera' "
                              f"(4x4 numbers): {exc}") from exc
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise GesturearmError(f"--camera-pose {path}: T_world_camera must be 4x4 finite numbers")
    return T


class _Synthetic:
    """The scripted teleop session (scenarios/teleop/script.py) rendered frame by frame."""

    def __init__(self, args):
        import numpy as np

        from perception.synthetic.noise import TofNoise
        from perception.synthetic.scene import Camera, SceneConfig, SceneRenderer
        from perception.synthetic.scripts import OPERATOR_X, default_operator

        self.cam = Camera.front(args.resolution, operator_x=OPERATOR_X)
        noise = TofNoise.at_mm(args.noise_mm)
        self.renderer = SceneRenderer(self.cam, SceneConfig(noise=noise))
        self.op = default_operator()
        self.n = args.frames or 300
        self.fps = args.fps
        self.start_s = args.start_s
        self.rng = np.random.default_rng(args.seed)
        self.skipped, self.errors = 0, []

    def __iter__(self):
        from scenarios.teleop.script import moment

        for i in range(self.n):
            t = self.start_s + i / self.fps
            m = moment(t, self.op, self.cam)
            yield self.renderer.render(self.op, m.pose, round(t * 1e9), self.rng).frame


def _synthetic_teleop(args):
    return _Synthetic(args)


def add_perception_command(sub: argparse._SubParsersAction) -> None:
    """`gesturearm perception`: the perception node."""
    p = sub.add_parser("perception", help="the perception node: depth frames in, hands out",
                       description="Tracks both hands in each depth frame (geodesic extremities "
                       "from the head), classifies palm/fist, tracks the right arm (particle "
                       "filter) and its dynamic gesture (idle/preparation/pointing/hello/"
                       "retraction), and optionally publishes HandStates and GestureStates over "
                       "Zenoh (--publish), writes a video (--video) and one JSON line per "
                       "frame (--dump). Recorded folders hold 16-bit PNGs and a camera.json "
                       "{fx, fy, cx, cy, depth_unit_m[, T_world_camera]}.")
    p.add_argument("--source", default="synthetic:teleop",
                   help="synthetic:teleop (default), recorded:DIR (PNG16 folder or .npz), "
                        "realsense (the first RealSense camera connected), realsense:SERIAL, or "
                        "realsense:FILE (a .db3/.bag recording of one; see `export realsense`)")
    p.add_argument("--camera-pose", default=None,
                   help="realsense: a JSON file {\"T_world_camera\": 4x4} placing the camera in "
                        "the world (x forward, z up, robot base); without it hands are in the "
                        "camera frame and the dynamic gestures are off")
    p.add_argument("--frames", type=int, default=0, help="stop after N frames (0: all / 300)")
    p.add_argument("--fps", type=float, default=30.0, help="camera rate (default: 30)")
    p.add_argument("--resolution", default="224x171", choices=["224x171", "320x240", "640x480"])
    p.add_argument("--noise-mm", type=float, default=5.0, help="synthetic ToF noise at 1 m")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--start-s", type=float, default=0.0, help="synthetic: script time to start at")
    p.add_argument("--sr305", action="store_true", help="use the SR305 intrinsics (shared data)")
    p.add_argument("--posture-model", default=None, help="a model from `train posture`")
    p.add_argument("--no-posture", action="store_true", help="skip palm/fist (posture unknown)")
    p.add_argument("--centre-model", default=None,
                   help="a hand-centre model (default: the shipped one, learnt on synthetic hands)")
    p.add_argument("--no-centre-model", action="store_true",
                   help="place each hand's centre by the constant surface offset instead "
                        "(palm 14 mm, fist 0.65 of its radius, behind the surface seen)")
    p.add_argument("--ranker", default=None,
                   help="a hand-candidate model that picks the hands among the tracker's "
                        "candidates (default: the shipped one, learnt on synthetic frames)")
    p.add_argument("--no-ranker", action="store_true",
                   help="pick the hands by the tracker's fixed rules instead (ends of the body "
                        "first, then by size and distance along the body)")
    add_pixels_argument(p)
    p.add_argument("--no-gestures", action="store_true",
                   help="skip the dynamic gestures (particle-filter arm angles -> five-state "
                   "classifier -> GestureState; on by default for frames with a world pose)")
    p.add_argument("--video", default=None, help="write an MP4 of the tracked hands")
    p.add_argument("--dump", default=None, help="write one JSON line per frame")
    p.add_argument("--mcap", default=None, metavar="F.mcap",
                   help="record the HandStates and GestureStates with Foxglove's views of them (the "
                        "depth image with the hands drawn, the hands in 3D) into an MCAP file")
    add_view_arguments(p)
    p.add_argument("--publish", action="store_true",
                   help="publish HandStates (and GestureStates) over Zenoh")
    p.add_argument("--wait-subscriber", type=float, default=0.0,
                   help="with --publish: wait up to S seconds for a subscriber first")
    p.add_argument("--realtime", action="store_true", help="pace frames at --fps, wall-clock stamps")
    add_transport_args(p)
    p.set_defaults(func=_perception)
