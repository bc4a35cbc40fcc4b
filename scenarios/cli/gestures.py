"""`import`, `train gestures` and `eval gestures --model --data`: the user's own gesture vocabulary."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bridge.errors import GesturearmError
from scenarios.cli.progress import progress


def _import(args: argparse.Namespace) -> int:
    from perception.skeleton.folder import import_msrc12, import_utkinect

    src = Path(args.src)
    if not src.is_dir():
        raise GesturearmError(f"no {args.dataset} folder at {src}")
    if args.dataset == "utdmhad":
        from perception.sources.utdmhad import import_utdmhad

        cam = None
        if args.camera:
            try:
                cam = json.loads(Path(args.camera).read_text())
            except (OSError, json.JSONDecodeError) as exc:
                raise GesturearmError(f"--camera {args.camera}: not a readable camera.json ({exc})") from exc
        subjects = {int(s) for s in args.subjects.split(",")} if args.subjects else None
        print(json.dumps(import_utdmhad(src, Path(args.dst), lambda it: progress(it, "recordings", " rec"),
                                        camera=cam, subjects=subjects)))
        return 0
    fn = import_msrc12 if args.dataset == "msrc12" else import_utkinect
    n = fn(src, Path(args.dst))
    print(json.dumps({"dataset": args.dataset, "dst": args.dst, "segments": n}))
    return 0


def _train_gestures(args: argparse.Namespace) -> int:
    from perception.skeleton.folder import read_folder
    from perception.skeleton.model import GestureModel

    recs = read_folder(Path(args.data))
    model = GestureModel(window_s=args.window).fit(
        recs, progress=lambda it: progress(it, "recordings", " rec"))
    model.meta["data"] = str(args.data)
    saved = model.save(Path(args.out))
    print(json.dumps({"model": str(saved), "description": str(saved.with_suffix(".json")),
                      "classes": model.classes, **model.meta}))
    return 0


def eval_gestures_folder(args: argparse.Namespace) -> int:
    """`eval gestures --model M --data DIR`: a trained vocabulary on a labelled folder."""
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
    p = sub.add_parser("import", help="convert real recordings into the project's formats",
                       description="msrc12, utkinect: Kinect skeletons into the gesture folder format, "
                       "one skeleton CSV per recording (t_s, <joint>_x/_y/_z) and labels.csv "
                       "(file,start_s,end_s,label); MSRC-12 segments span 0.9 s before to 0.4 s after "
                       "each tagged action point, UTKinect uses its ranges. utdmhad: UTD-MHAD's Kinect "
                       "depth as .npz recordings with hand truth from its skeleton (NAME.hands.json) "
                       "and camera.json (intrinsics and camera pose fitted on the data, with the fits' "
                       "residuals), for `eval perception --real DST`.")
    p.add_argument("dataset", choices=["msrc12", "utkinect", "utdmhad"])
    p.add_argument("--subjects", default="",
                   help="utdmhad: comma-separated subjects to import (default: all)")
    p.add_argument("--camera", default="", help="utdmhad: use this camera.json (another import's) instead of "
                   "fitting the camera on the recordings imported (keeps held-out subjects' truth out of it)")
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
