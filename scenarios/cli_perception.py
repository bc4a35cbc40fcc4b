"""Perception subcommands: `perception`, `eval perception`, `train posture`, `eval posture`,
`export posture-data`.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from bridge.errors import GesturearmError
from bridge.transport import add_transport_args, transport_from_args


def _progress(it, desc: str, unit: str = "img"):
    from tqdm import tqdm

    return tqdm(it, desc=desc, unit=unit, file=sys.stderr, leave=False)


def _perception(args: argparse.Namespace) -> int:
    import numpy as np

    from perception.draw import draw_result
    from perception.pipeline import Perception, dump_line
    from perception.posture.classifier import PostureClassifier

    frames = _frames(args)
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
    per = Perception(posture, centre=centre, ranker=ranker)
    gestures = None  # made on the first frame with a world pose (the arm angles need it)
    node = None
    if args.publish:
        from bridge.transport import Node

        node = Node("perception", transport_from_args(args))
        if args.wait_subscriber:
            node.wait_for_subscriber(node.keys.hand("right"), args.wait_subscriber)
        print("perception publishing", flush=True)
    dump = open(args.dump, "w") if args.dump else None  # noqa: SIM115 - closed below
    writer = None
    totals, detected, n = [], 0, 0
    t_start = time.perf_counter()
    try:
        for i, frame in enumerate(frames):
            if args.realtime:
                due = t_start + i / args.fps
                while (w := due - time.perf_counter()) > 0:
                    time.sleep(w)
                frame.stamp_ns = time.time_ns()
            res = per.process(frame)
            totals.append(res.stage_ms["total"])
            n += 1
            detected += any(h.detected for h in res.hands.values())
            if node is not None:
                for msg in per.to_hand_states(res, "world" if frame.frame_id != "camera" else "camera"):
                    node.publish(node.keys.hand(msg.side), msg)
            if gestures is None and not args.no_gestures and frame.frame_id != "camera":
                from perception.gestures.arm_gestures import ArmGestures
                from perception.training.defaults import default_five_state_model

                gestures = ArmGestures(default_five_state_model())
            if gestures is not None and frame.frame_id != "camera":
                t_g = time.perf_counter()
                g = gestures.update(frame, res.head_world, {s: h.p_world if h.detected else None
                                                            for s, h in res.hands.items()})
                totals[-1] += (time.perf_counter() - t_g) * 1e3  # part of perception's cost
                if node is not None:
                    for msg in gestures.messages(g, frame.stamp_ns):
                        node.publish(node.keys.gesture(msg.side), msg)
            if dump is not None:
                dump.write(json.dumps(dump_line(i, res, frame)) + "\n")
            if args.video:
                import cv2

                img = draw_result(frame, res, 2)
                if writer is None:
                    Path(args.video).parent.mkdir(parents=True, exist_ok=True)
                    writer = cv2.VideoWriter(str(args.video), cv2.VideoWriter_fourcc(*"mp4v"),
                                             args.fps, (img.shape[1], img.shape[0]))
                writer.write(img)
    finally:
        if dump is not None:
            dump.close()
        if writer is not None:
            writer.release()
        if node is not None:
            node.close()
    skipped = getattr(frames, "skipped", 0)
    summary = {"frames": n, "frames_with_a_hand": detected, "skipped_frames": skipped,
               "ms_per_frame": {"p50": round(float(np.median(totals)), 2) if totals else None,
                                "p99": round(float(np.percentile(totals, 99)), 2) if totals else None}}
    if skipped:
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
    if kind == "synthetic" and arg in ("teleop", ""):
        return _synthetic_teleop(args)
    raise GesturearmError(f"--source must be synthetic:teleop or recorded:DIR, got {args.source!r}")


class _Synthetic:
    """The scripted teleop session (scenarios/teleop_script.py) rendered frame by frame."""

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
        from scenarios.teleop_script import moment

        for i in range(self.n):
            t = self.start_s + i / self.fps
            m = moment(t, self.op, self.cam)
            yield self.renderer.render(self.op, m.pose, round(t * 1e9), self.rng).frame


def _synthetic_teleop(args):
    return _Synthetic(args)


def _eval_perception(args: argparse.Namespace) -> int:
    from perception.eval.perception import EvalConfig, evaluate, markdown
    from scenarios.report import write_results

    cfg = EvalConfig.quick() if args.quick else EvalConfig()
    if args.frames:
        cfg.frames_per_run = args.frames
    out_dir = Path(args.json).parent
    res = evaluate(cfg, out_dir, progress=lambda m: print(m, file=sys.stderr))
    write_results(Path(args.json), res, markdown(res))
    print(markdown(res))
    print(f"wrote {args.json}, {Path(args.json).with_suffix('.md')}"
          + (f" and {res['examples_png']}" if "examples_png" in res else ""))
    return 0


def _eval_gestures(args: argparse.Namespace) -> int:
    if args.model:
        if not args.data:
            raise GesturearmError("eval gestures --model needs --data DIR (a labelled folder)")
        return _eval_gestures_folder(args)
    from perception.eval.gestures import evaluate, markdown
    from scenarios.report import write_results

    root = Path(args.data) if args.data else Path(__file__).resolve().parents[2] / "shared" / "data"
    res = evaluate(root, args.quick)
    write_results(Path(args.json), res, markdown(res))
    print(f"wrote {args.json} and {Path(args.json).with_suffix('.md')}")
    return 0


def _train_posture(args: argparse.Namespace) -> int:
    from perception.posture.classifier import PostureClassifier
    from perception.posture.folders import load_posture_folder

    crops, labels, skipped = load_posture_folder(Path(args.data))
    for msg in skipped:
        print(f"skipped {msg}", file=sys.stderr)
    clf = PostureClassifier(args.method, C=args.C, vocabulary_size=args.words)
    clf.fit(crops, labels, progress=lambda it: _progress(it, "features"))
    clf.meta.update(data=str(args.data), skipped=len(skipped))
    saved = clf.save(Path(args.out))
    print(json.dumps({"model": str(saved), "description": str(saved.with_suffix(".json")),
                      "method": args.method, **clf.meta}))
    return 0


def _eval_posture(args: argparse.Namespace) -> int:
    import numpy as np

    from perception.posture.classifier import CLASSES, PostureClassifier
    from perception.posture.folders import load_posture_folder

    clf = PostureClassifier.load(Path(args.model))
    crops, labels, skipped = load_posture_folder(Path(args.data))
    pred = np.array(clf.predict_many(crops))
    y = np.array(labels)
    res = {"accuracy": round(float((pred == y).mean()), 4),
           "per_class": {c: (round(float((pred[y == c] == c).mean()), 4) if np.any(y == c) else None)
                         for c in CLASSES},
           "n": {c: int((y == c).sum()) for c in CLASSES}, "skipped_files": len(skipped),
           "model": str(args.model), "method": clf.method}
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(res, indent=2))
    print(json.dumps(res))
    return 0


def _export_posture(args: argparse.Namespace) -> int:
    from perception.posture.folders import write_posture_folder
    from perception.training.crops import tracked_crops

    ops = list(range(args.first_operator, args.first_operator + args.operators))
    samples = _progress(tracked_crops(ops, args.frames, args.resolution, seed=args.seed), "crops")
    counts = write_posture_folder(Path(args.out), samples, args.kind)
    print(json.dumps({"out": args.out, "written": counts, "operators": ops}))
    return 0


def add_perception_commands(sub: argparse._SubParsersAction, eval_sub, train_sub) -> None:
    """Register the perception subcommands."""
    p = sub.add_parser("perception", help="the perception node: depth frames in, hands out",
                       description="Tracks both hands in each depth frame (geodesic extremities "
                       "from the head), classifies palm/fist, tracks the right arm (particle "
                       "filter) and its dynamic gesture (idle/preparation/pointing/hello/"
                       "retraction), and optionally publishes HandStates and GestureStates over "
                       "Zenoh (--publish), writes a video (--video) and one JSON line per "
                       "frame (--dump). Recorded folders hold 16-bit PNGs and a camera.json "
                       "{fx, fy, cx, cy, depth_unit_m[, T_world_camera]}.")
    p.add_argument("--source", default="synthetic:teleop",
                   help="synthetic:teleop (default) or recorded:DIR (PNG16 folder or .npz)")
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
    p.add_argument("--no-gestures", action="store_true",
                   help="skip the dynamic gestures (particle-filter arm angles -> five-state "
                   "classifier -> GestureState; on by default for frames with a world pose)")
    p.add_argument("--video", default=None, help="write an MP4 of the tracked hands")
    p.add_argument("--dump", default=None, help="write one JSON line per frame")
    p.add_argument("--publish", action="store_true",
                   help="publish HandStates (and GestureStates) over Zenoh")
    p.add_argument("--wait-subscriber", type=float, default=0.0,
                   help="with --publish: wait up to S seconds for a subscriber first")
    p.add_argument("--realtime", action="store_true", help="pace frames at --fps, wall-clock stamps")
    add_transport_args(p)
    p.set_defaults(func=_perception)

    e = eval_sub.add_parser("perception", help="tracking and posture on held-out synthetic operators",
                            description="Runs (resolution x noise 0/5/10 mm) of random front-view "
                            "scenes with operators never used for training: detection rate, centre "
                            "and orientation error, palm/fist accuracy of the seed's SIFT-BoW-SVM "
                            "and ours, ms per frame. Writes JSON, a markdown table and a PNG.")
    e.add_argument("--json", required=True, help="output JSON (a .md and a PNG are written beside)")
    e.add_argument("--quick", action="store_true", help="a small smoke run")
    e.add_argument("--frames", type=int, default=0, help="frames per run (default: 400)")
    e.set_defaults(func=_eval_perception)

    e = eval_sub.add_parser("gestures", help="five-state classifier, real Kinect data, assembly gestures",
                            description="The arm-gesture seed's five-state MLP with and without "
                            "its RBF feedback on operators never seen (per-class TP/FP, Table II "
                            "layout), segment classification of the real MSRC-12 and "
                            "UTKinect skeletons with persons held out, and the assembly "
                            "gestures from rendered top-view depth (offline confusion; online "
                            "steps of whole task streams).")
    e.add_argument("--json", required=True)
    e.add_argument("--quick", action="store_true")
    e.add_argument("--data", default=None, help="with --model: a labelled folder; else the folder "
                   "with msrc12/ and utkinect/ (default: ../shared/data next to the project)")
    e.add_argument("--model", default=None, help="a model from `train gestures`: evaluate it on --data")
    e.set_defaults(func=_eval_gestures)

    e = eval_sub.add_parser("posture", help="accuracy of a posture model on a folder",
                            description="DIR holds palm/ and fist/ subfolders of images.")
    e.add_argument("--model", required=True)
    e.add_argument("--data", required=True)
    e.add_argument("--json", required=True)
    e.set_defaults(func=_eval_posture)

    t = train_sub.add_parser("posture", help="train palm/fist on a folder of images",
                             description="DIR holds palm/ and fist/ subfolders of image files "
                             "(PNG/JPEG, 8- or 16-bit; greyscale or depth crops of any size). "
                             "The model is saved with its method, classes and format version.")
    t.add_argument("--data", required=True)
    t.add_argument("--out", required=True)
    t.add_argument("--method", default="shape_svm", choices=["shape_svm", "sift_bow_svm"])
    t.add_argument("--C", type=float, default=1000.0, help="SVM C (default: 1000, as the seed)")
    t.add_argument("--words", type=int, default=50, help="SIFT vocabulary size")
    t.set_defaults(func=_train_posture)


def add_export_command(sub: argparse._SubParsersAction) -> None:
    """`gesturearm export posture-data`."""
    x = sub.add_parser("export", help="write synthetic datasets in the folder formats")
    xs = x.add_subparsers(dest="what", metavar="WHAT", required=True)
    p = xs.add_parser("posture-data", help="tracked synthetic hand crops as palm/ fist/ PNGs",
                      description="Renders random operators, tracks their hands and writes the "
                      "crops the tracker produced (16-bit PNG: depth in mm, or amplitude).")
    p.add_argument("--out", required=True)
    p.add_argument("--operators", type=int, default=6)
    p.add_argument("--first-operator", type=int, default=0)
    p.add_argument("--frames", type=int, default=30, help="frames per operator")
    p.add_argument("--resolution", default="224x171", choices=["224x171", "320x240", "640x480"])
    p.add_argument("--kind", default="depth", choices=["depth", "amplitude"])
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_export_posture)


def _teleop(args: argparse.Namespace) -> int:
    if args.realtime:
        from scenarios.teleop_rt import main_realtime

        return main_realtime(args)
    from scenarios.teleop import main_lockstep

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
    p.add_argument("--video", action="store_true", help="also write teleop.mp4")
    p.set_defaults(func=_teleop)


def _import(args: argparse.Namespace) -> int:
    from perception.skeleton.folder import import_msrc12, import_utkinect

    fn = import_msrc12 if args.dataset == "msrc12" else import_utkinect
    src = Path(args.src)
    if not src.is_dir():
        raise GesturearmError(f"no {args.dataset} folder at {src}")
    n = fn(src, Path(args.dst))
    print(json.dumps({"dataset": args.dataset, "dst": args.dst, "segments": n}))
    return 0


def _train_gestures(args: argparse.Namespace) -> int:
    from perception.skeleton.folder import read_folder
    from perception.skeleton.model import GestureModel

    recs = read_folder(Path(args.data))
    model = GestureModel(window_s=args.window).fit(
        recs, progress=lambda it: _progress(it, "recordings", " rec"))
    model.meta["data"] = str(args.data)
    saved = model.save(Path(args.out))
    print(json.dumps({"model": str(saved), "description": str(saved.with_suffix(".json")),
                      "classes": model.classes, **model.meta}))
    return 0


def _eval_gestures_folder(args: argparse.Namespace) -> int:
    from perception.skeleton.folder import read_folder
    from perception.skeleton.model import GestureModel, evaluate_folder

    model = GestureModel.load(Path(args.model))
    res = evaluate_folder(model, read_folder(Path(args.data)))
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(res, indent=2))
    print(json.dumps({k: res[k] for k in ("frame_accuracy", "segment_accuracy", "segments")}))
    return 0


def add_gesture_folder_commands(sub, train_sub) -> None:
    """`import msrc12|utkinect SRC DST` and `train gestures`."""
    p = sub.add_parser("import", help="convert shared Kinect recordings into the gesture folder format",
                       description="Writes one skeleton CSV per recording (t_s, <joint>_x/_y/_z) "
                       "and labels.csv (file,start_s,end_s,label). MSRC-12 segments span 0.9 s "
                       "before to 0.4 s after each tagged action point; UTKinect uses its ranges.")
    p.add_argument("dataset", choices=["msrc12", "utkinect"])
    p.add_argument("src")
    p.add_argument("dst")
    p.set_defaults(func=_import)
    t = train_sub.add_parser("gestures", help="learn a gesture vocabulary from a labelled folder",
                             description="DIR: labels.csv + skeleton CSVs (see README). Saves the "
                             "model with its feature version and class names.")
    t.add_argument("--data", required=True)
    t.add_argument("--out", required=True)
    t.add_argument("--window", type=float, default=1.3, help="window length [s] (default 1.3)")
    t.set_defaults(func=_train_gestures)
