"""`eval perception|gestures|posture`, `train posture` and `export posture-data`."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bridge.errors import GesturearmError
from scenarios.cli.progress import progress


def _eval_real(args: argparse.Namespace) -> int:
    from perception.eval.real import draw_misses, evaluate_real, markdown, public
    from perception.hands import TrackerConfig
    from perception.pipeline import Perception
    from perception.training.defaults import (
        default_candidate_model,
        default_centre_model,
        default_posture_model,
    )
    from scenarios.report import write_results

    pixels = load_pixel_model(args.pixels)
    per = Perception(default_posture_model(), centre=default_centre_model(), ranker=default_candidate_model(),
                     pixels=pixels, config=TrackerConfig(pixel_mode_min_mass=args.pixel_modes))
    out = Path(args.json)
    runs = [evaluate_real(Path(root), per, lambda it: progress(it, "recordings", " rec"))
            for root in args.real]
    png = [draw_misses(r, out.with_name(f"{out.stem}_real{i}.png")) for i, r in enumerate(runs)]
    used = {"pixels": None if pixels is None else str(args.pixels), "pixel_modes": args.pixel_modes,
            "pixels_meta": getattr(pixels, "meta", None)}
    res = {"real": [public(r) | {"png": str(p) if p else None} | used for r, p in zip(runs, png)], "runs": []}
    forest = ("no hand-pixel forest (`--pixels none`)" if pixels is None else
              f"hand-pixel forest `{args.pixels}`: {pixels.meta.get('source', pixels.meta)}")
    note = (f"Candidates vetoed by the {forest}. *Truth on the person*: the share of counted true hands "
            "whose point lies on the depth image (a skeleton joint off the person cannot be found from the "
            "depth); the last column is the detection over those alone.\n\n")
    write_results(out, res, note + "\n".join(markdown(r) for r in runs), page="eval-perception-real")
    print(f"wrote {out}, {out.with_suffix('.md')} and the PNGs of misses: {[str(p) for p in png if p]}")
    return 0


def add_pixels_argument(parser: argparse.ArgumentParser) -> None:
    """`--pixels MODEL`, read by `load_pixel_model` (perception, eval perception, export hand-crops)."""
    parser.add_argument("--pixels", default="default", metavar="MODEL",
                        help="the hand-pixel forest that vetoes candidates it does not take for hands (feet, "
                             "knees): `default` (the shipped one, learnt on real Kinect recordings and "
                             "synthetic frames), `none`, or a file from `train hand-pixels`")


def load_pixel_model(name: str):
    """The hand-pixel forest `--pixels` names: `default`, `none` (no veto) or a model file."""
    from perception.hands.pixels import HandPixelModel
    from perception.training.defaults import default_hand_pixel_model

    if name == "none":
        return None
    return default_hand_pixel_model() if name == "default" else HandPixelModel.load(Path(name))


def _train_hand_pixels(args: argparse.Namespace) -> int:
    from perception.eval.real import find_recordings
    from perception.hands.pixels import HandPixelModel
    from perception.training.hand_pixels import Rows, real_rows, synthetic_rows, train_hand_pixels

    subjects = {int(s) for s in args.subjects.split(",")} if args.subjects else None
    model, rows = HandPixelModel(seed=args.seed), Rows()
    for root in args.real:
        recs = find_recordings(Path(root))
        real_rows(progress(recs, f"real {root}", " rec"), model.offsets_, rows,
                  keep=None if subjects is None else subjects.__contains__)
    if args.synthetic_operators:
        synthetic_rows(args.synthetic_operators, args.synthetic_frames, args.resolutions.split(","),
                       model.offsets_, rows, progress=lambda it: progress(it, "synthetic", " run"))
    if not rows.y:
        raise GesturearmError("no training pixels: give --real folders with hand truth or "
                              "--synthetic-operators")
    model = train_hand_pixels(model, rows, max_rows=args.max_rows)
    model.meta.update(real=[str(r) for r in args.real], subjects_kept=sorted(subjects) if subjects else "all")
    saved = model.save(Path(args.out))
    print(json.dumps({"model": str(saved), **model.meta}))
    return 0


def _eval_perception(args: argparse.Namespace) -> int:
    from perception.eval.perception import EvalConfig, evaluate, markdown
    from scenarios.report import write_results

    if args.real:
        return _eval_real(args)

    cfg = EvalConfig.quick() if args.quick else EvalConfig()
    if args.frames:
        cfg.frames_per_run = args.frames
    out_dir = Path(args.json).parent
    res = evaluate(cfg, out_dir, progress=lambda m: print(m, file=sys.stderr),
                   pixels=load_pixel_model(args.pixels))
    page = None if args.quick or args.frames else "eval-perception"
    write_results(Path(args.json), res, markdown(res), page=page)
    print(f"wrote {args.json}, {Path(args.json).with_suffix('.md')}"
          + (f" and {res['examples_png']}" if "examples_png" in res else ""))
    return 0


def _eval_gestures(args: argparse.Namespace) -> int:
    if args.model:
        if not args.data:
            raise GesturearmError("eval gestures --model needs --data DIR (a labelled folder)")
        from scenarios.cli.gestures import eval_gestures_folder

        return eval_gestures_folder(args)
    from perception.eval.gestures import evaluate, markdown
    from scenarios.paths import SHARED_DATA
    from scenarios.report import write_results

    root = Path(args.data) if args.data else SHARED_DATA
    res = evaluate(root, args.quick)
    page = None if args.quick or args.data else "eval-gestures"
    write_results(Path(args.json), res, markdown(res), page=page)
    print(f"wrote {args.json} and {Path(args.json).with_suffix('.md')}")
    return 0


def _train_posture(args: argparse.Namespace) -> int:
    from perception.posture.classifier import PostureClassifier
    from perception.posture.folders import load_posture_folder_named
    from perception.posture.selection import choose_method, cross_validate, person_groups

    crops, labels, skipped, names = load_posture_folder_named(Path(args.data))
    for msg in skipped:
        print(f"skipped {msg}", file=sys.stderr)
    params = {"C": args.C, "vocabulary_size": args.words}
    cv = None
    method = args.method
    if method == "auto":
        cv = cross_validate(crops, labels, person_groups(names), folds=args.folds,
                            progress=lambda it: progress(it, "cross-validation", " method"), **params)
        if not cv["grouped_by_person"]:
            print("warning: no two files share a person prefix (PERSON_xxx.png), so the folds are not "
                  "grouped by person and the scores are of people the methods were trained on",
                  file=sys.stderr)
        method = choose_method(cv)
        for m, r in cv["methods"].items():
            print(f"{m}: palm {r['palm']:.4f}, fist {r['fist']:.4f} (score {r['score']:.4f})"
                  + ("  <- chosen" if m == method else ""), file=sys.stderr)
    clf = PostureClassifier(method, **params)
    clf.fit(crops, labels, progress=lambda it: progress(it, "features"))
    clf.meta.update(data=str(args.data), skipped=len(skipped), chosen_by="grouped cross-validation"
                    if cv else "--method", cross_validation=cv)
    saved = clf.save(Path(args.out))
    print(json.dumps({"model": str(saved), "description": str(saved.with_suffix(".json")),
                      "method": method, **clf.meta}))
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
    samples = progress(tracked_crops(ops, args.frames, args.resolution, seed=args.seed), "crops")
    counts = write_posture_folder(Path(args.out), samples, args.kind)
    print(json.dumps({"out": args.out, "written": counts, "operators": ops}))
    return 0


def add_eval_train_commands(eval_sub, train_sub) -> None:
    """`eval perception|gestures|posture` and `train posture`."""
    e = eval_sub.add_parser("perception", help="tracking and posture on held-out synthetic operators",
                            description="Runs (resolution x noise 0/5/10 mm) of random front-view "
                            "scenes with operators never used for training: detection rate, centre "
                            "and orientation error, palm/fist accuracy of the seed's SIFT-BoW-SVM "
                            "and ours, ms per frame. Writes JSON, a markdown table and a PNG.")
    e.add_argument("--json", required=True, help="output JSON (a .md and a PNG are written beside)")
    e.add_argument("--quick", action="store_true", help="a small smoke run")
    e.add_argument("--frames", type=int, default=0, help="frames per run (default: 400)")
    e.add_argument("--real", action="append", default=[], metavar="DIR",
                   help="instead, real recordings with hand truth (NAME.npz + NAME.hands.json, as "
                        "`gesturearm import utdmhad` writes them): detection within 10 / 5 cm of the raised "
                        "or held-out hands, false hands per frame, centre error, time; repeatable")
    e.add_argument("--pixel-modes", type=float, default=0.0, metavar="MASS",
                   help="with --real: also take the forest's densest hand places of this mass as hands "
                        "when fewer than two are found (TrackerConfig.pixel_mode_min_mass; 0: off)")
    add_pixels_argument(e)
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
                             "(PNG/JPEG, 8- or 16-bit; colour photos, greyscale IR/amplitude or depth "
                             "crops of any size). By default the method is chosen by cross-validation "
                             "grouped by person (a file's person is its name up to the first _ or -): "
                             "each method is scored on people it was not trained on, by its worse "
                             "class's recall; the scores and the choice are printed and stored in the "
                             "model's .json. The model is saved with its method, classes and format.")
    t.add_argument("--data", required=True)
    t.add_argument("--out", required=True)
    t.add_argument("--method", default="auto", choices=["auto", "shape_svm", "sift_bow_svm", "hog_svm"],
                   help="auto (default): the best of the three by grouped cross-validation")
    t.add_argument("--folds", type=int, default=5, help="cross-validation folds for --method auto")
    t.add_argument("--C", type=float, default=1000.0, help="SVM C (default: 1000, as the seed)")
    t.add_argument("--words", type=int, default=50, help="SIFT vocabulary size")
    t.set_defaults(func=_train_posture)

    t = train_sub.add_parser("hand-pixels", help="train the hand-pixel forest on recordings with hand truth",
                             description="Fits the per-pixel hand forest (depth-difference features, "
                             "Shotton et al. 2011) that vetoes the tracker's candidates, on the body "
                             "pixels of real recordings with hand truth (NAME.npz + NAME.hands.json) and "
                             "of synthetic training operators. Keep the subjects you test on out "
                             "(--subjects).")
    t.add_argument("--real", action="append", default=[], metavar="DIR",
                   help="a folder of recordings with hand truth; repeatable")
    t.add_argument("--subjects", default="",
                   help="only these subjects of --real (names aNN_sS_tT), e.g. 1,2,3,4")
    t.add_argument("--synthetic-operators", type=int, default=48,
                   help="synthetic training operators (0: none)")
    t.add_argument("--synthetic-frames", type=int, default=4,
                   help="frames per operator, resolution and noise")
    t.add_argument("--resolutions", default="224x171,320x240,640x480",
                   help="synthetic cameras, comma-separated")
    t.add_argument("--max-rows", type=int, default=1_000_000,
                   help="pixels the forest is fitted on, drawn at random from all (memory: 1.6 kB each)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--out", required=True, help="model path (NAME.npz + NAME.json are written)")
    t.set_defaults(func=_train_hand_pixels)


def _export_hand_crops(args: argparse.Namespace) -> int:
    from perception.pipeline import Perception
    from perception.training.defaults import default_candidate_model, default_centre_model
    from perception.training.real_crops import export_crops

    recs = [Path(r) for r in args.recording]
    missing = [str(r) for r in recs if not r.exists()]
    if missing:
        raise GesturearmError(f"no such recording: {', '.join(missing)}")
    per = Perception(centre=default_centre_model(), ranker=default_candidate_model(),
                     pixels=load_pixel_model(args.pixels))
    written = export_crops(recs, per, Path(args.out), args.label, args.person, args.kind,
                           progress=lambda it: progress(it, "recordings", " rec"))
    print(json.dumps({"out": args.out, "label": args.label, "person": args.person, "written": written}))
    return 0


def add_export_command(sub: argparse._SubParsersAction) -> None:
    """`gesturearm export posture-data`, `export hand-crops` and `export realsense`."""
    x = sub.add_parser("export", help="write datasets in the folder formats")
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

    p = xs.add_parser("hand-crops", help="your recordings' tracked hands as posture crops",
                      description="Runs the default perception over recordings (NAME.npz or a PNG folder) "
                      "and writes every tracked hand as a 16-bit PNG crop into OUT/LABEL/, named "
                      "PERSON_RECORDING_FRAME_SIDE.png, for `gesturearm train posture`. Record the open "
                      "palm and the fist separately and export each under its label. With NAME.hands.json "
                      "beside a recording, only hands within 10 cm of a true hand are written.")
    p.add_argument("--recording", action="append", required=True, metavar="REC",
                   help="a recording; repeatable")
    p.add_argument("--label", required=True, choices=["palm", "fist"], help="what the hands in them show")
    p.add_argument("--person", required=True,
                   help="who is in them (no _ - or spaces): the folds are grouped by it")
    p.add_argument("--out", required=True, help="the posture folder (LABEL/ is made in it)")
    p.add_argument("--kind", default="depth", choices=["depth", "amplitude"])
    add_pixels_argument(p)
    p.set_defaults(func=_export_hand_crops)

    from scenarios.cli.camera import add_export_realsense

    add_export_realsense(xs)
