"""`gesturearm eval perception`: tracking and posture on held-out synthetic operators.

Posture classifiers (the seed's SIFT-BoW-SVM and ours) and the hand-centre model
are trained on crops the tracker produced for training operators (numbers
0..n_train-1) over every resolution and noise level, and the candidate ranking
(`candidate_model`) on every candidate it weighed there; every run then renders
operators never used for training (numbers from 1000 on). The centre error is
reported for the learnt centre and, beside it, for the constant surface offset
(`tracker.apply_surface_bias`) on the same hands. A hand counts for the detection rate when it
lies wholly in the image and does not touch the torso (8 cm); hands closer to
the torso are reported apart (the geodesic method's weak spot), and so are hands
whose tip, wrist and centre lie in the image but part of which crosses its
border (the tracker refuses a blob cut by the border: its centre would be off).
The detection rate is given with the ranking and, on the same frames, with the
tracker's fixed rules for the choice.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.hands import apply_surface_bias
from perception.hands.candidates import CandidateModel
from perception.hands.centre import CentreModel
from perception.hands.pixels import HandPixelModel
from perception.pipeline import Perception
from perception.posture.classifier import PostureClassifier
from perception.posture.features import amplitude_features, hand_crop, shape_features
from perception.synthetic.noise import TofNoise
from perception.synthetic.poses import sample_front, torso_distance
from perception.synthetic.scene import RESOLUTIONS, SceneConfig, SceneRenderer
from perception.training.crops import operator, tracked_crops
from perception.training.defaults import train_centre, train_ranker

NOISES_MM = (0.0, 5.0, 10.0)
# the seed's classifier on the amplitude crop; ours on the depth and amplitude crops, and on
# the depth crop alone (what it does for a camera without an amplitude image)
POSTURE_METHODS = ("sift_bow_svm", "ours", "ours_depth_only")


@dataclass
class EvalConfig:
    """Sizes of the evaluation."""

    frames_per_run: int = 400
    train_operators: int = 48
    train_frames_per_operator: int = 24
    test_operator_start: int = 1000
    test_operators: int = 30
    resolutions: tuple[str, ...] = tuple(RESOLUTIONS)
    noises_mm: tuple[float, ...] = NOISES_MM
    seed: int = 0

    @classmethod
    def quick(cls) -> EvalConfig:
        """A small configuration for tests and a first look."""
        return cls(frames_per_run=12, train_operators=4, train_frames_per_operator=12,
                   test_operators=4, resolutions=("224x171",), noises_mm=(5.0,))


def train_models(cfg: EvalConfig, progress=None
                 ) -> tuple[dict[str, PostureClassifier], CentreModel, CandidateModel]:
    """Both posture classifiers, the centre model and the candidate ranking, trained on the
    same tracked frames of the training operators.
    """
    crops, candidates = [], []
    ops = list(range(cfg.train_operators))
    for res in cfg.resolutions:
        for mm in cfg.noises_mm:
            crops += list(tracked_crops(ops, cfg.train_frames_per_operator, res, TofNoise.at_mm(mm),
                                        seed=cfg.seed, candidates=candidates))
            if progress:
                progress(f"training crops {res} {mm:g} mm: {len(crops)}")
    labels = [c.posture for c in crops]
    sift = PostureClassifier("sift_bow_svm").fit([c.amplitude for c in crops], labels)
    ours = PostureClassifier("shape_svm").fit([c.depth for c in crops], labels,
                                              amplitudes=[c.amplitude for c in crops])
    return {"sift_bow_svm": sift, "ours": ours}, train_centre(crops), train_ranker(candidates)


def _angle_deg(Ra: np.ndarray, Rb: np.ndarray) -> float:
    c = (np.trace(Ra.T @ Rb) - 1) / 2
    return float(np.degrees(np.arccos(np.clip(c, -1, 1))))


def _pct(values: list[float], qs=(50, 95)) -> dict[str, float | None]:
    if not values:
        return {f"p{q}": None for q in qs}
    return {f"p{q}": round(float(np.percentile(values, q)), 2) for q in qs}


def run_one(resolution: str, noise_mm: float, cfg: EvalConfig,
            classifiers: dict[str, PostureClassifier], centre_model: CentreModel | None = None,
            examples: list | None = None, ranker: CandidateModel | None = None,
            pixels: HandPixelModel | None = None) -> dict:
    """One (resolution, noise) run over fresh held-out operators. With a `ranker`, the same
    frames also go through the tracker's rules for the choice (`detection_rate_rules`).
    """
    rng = np.random.default_rng(cfg.seed * 7919 + int(noise_mm * 10) + len(resolution))
    ours = Perception(classifiers["ours"], centre=centre_model, ranker=ranker, pixels=pixels)
    # detection only: the centre places the hands, no posture is needed
    by_rules = Perception(centre=centre_model) if ranker is not None else None
    found_rules = 0
    visible = found = near_torso = near_torso_found = on_border = on_border_found = 0
    side_ok = side_n = false_hands = 0
    centre, centre_15, orient, forearm = [], [], [], []
    rule, rule_15 = [], []  # the constant surface offset's centre (by the reported posture)
    posture_hits = {m: {"palm": [0, 0], "fist": [0, 0]} for m in POSTURE_METHODS}
    stage: dict[str, list[float]] = {}
    for i in range(cfg.frames_per_run):
        op_i = cfg.test_operator_start + i % cfg.test_operators
        op = operator(op_i)
        s = sample_front(rng, resolution, op)
        rf = SceneRenderer(s.camera, SceneConfig(noise=TofNoise.at_mm(noise_mm))).render(op, s.pose, rng=rng)
        ours.reset()  # independent frames: no hands or posture labels carried over
        res = ours.process(rf.frame)
        for k, v in res.stage_ms.items():
            stage.setdefault(k, []).append(v)
        dist = float(np.linalg.norm(s.pose.position[:2] - s.camera.T_world_camera[:2, 3]))
        detected = [h for h in res.hands.values() if h.detected]
        # a hand reported where no true hand is (in view or not): what teleop would follow
        false_hands += sum(all(np.linalg.norm(h.p_world - gt.centre) >= 0.10
                               for gt in rf.hands.values()) for h in detected)
        if by_rules is not None:
            by_rules.reset()
            detected_rules = [h for h in by_rules.process(rf.frame).hands.values() if h.detected]
        eye = s.camera.T_world_camera[:3, 3]
        for side, gt in rf.hands.items():
            if not rf.in_view(side, whole=False):
                continue
            touching = torso_distance(op, s.pose, gt.centre) < 0.08
            match = None
            if detected:
                d = [np.linalg.norm(h.p_world - gt.centre) for h in detected]
                j = int(np.argmin(d))
                if d[j] < 0.10:
                    match = detected[j]
            if not rf.in_view(side):
                if not touching:  # tip, wrist and centre inside, but a part on the border
                    on_border += 1
                    on_border_found += match is not None
                continue
            if touching:
                near_torso += 1
                near_torso_found += match is not None
                continue
            visible += 1
            if by_rules is not None:
                found_rules += any(np.linalg.norm(h.p_world - gt.centre) < 0.10
                                   for h in detected_rules)
            if match is None:
                continue
            found += 1
            side_n += 1
            side_ok += match.side == side
            err = float(np.linalg.norm(match.p_world - gt.centre) * 1e3)
            centre.append(err)
            by_rule = copy.copy(match)
            apply_surface_bias(by_rule, match.posture, ours.tracker.config.palm_bias_m)
            err_rule = float(np.linalg.norm(rf.frame.to_world(by_rule.p_camera) - gt.centre) * 1e3)
            rule.append(err_rule)
            if 1.3 <= dist <= 1.7:
                centre_15.append(err)
                rule_15.append(err_rule)
            Rg = gt.rotation.copy()
            if Rg[:, 2] @ (eye - gt.centre) < 0:  # the visible side: normal toward the camera
                Rg[:, 1:] *= -1
            forearm.append(float(np.degrees(np.arccos(np.clip(Rg[:, 0] @ match.R_world[:, 0], -1, 1)))))
            if gt.posture == "palm":
                orient.append(_angle_deg(match.R_world, Rg))
            depth_c, amp_c = (hand_crop(rf.frame.depth, *match.pixels),
                              hand_crop(rf.frame.amplitude, *match.pixels))
            x = shape_features(depth_c)  # the depth crop's features, for both of ours
            for name, (label, _) in (
                    ("sift_bow_svm", classifiers["sift_bow_svm"].predict(amp_c)),
                    ("ours", classifiers["ours"].predict_features(
                        x, amplitude_features(depth_c, amp_c))),
                    ("ours_depth_only", classifiers["ours"].predict_features(x))):
                posture_hits[name][gt.posture][0] += label == gt.posture
                posture_hits[name][gt.posture][1] += 1
        if examples is not None and len(examples) < 6 and i % 5 == 0 and detected:
            examples.append((rf, res))  # once per frame (it was once per hand found)
    total = stage.get("total", [0.0])
    return {
        "resolution": resolution, "noise_mm": noise_mm, "frames": cfg.frames_per_run,
        "hands_in_view": visible,
        "detection_rate": round(found / visible, 4) if visible else None,
        "detection_rate_rules": (round(found_rules / visible, 4) if visible and by_rules is not None
                                 else None),
        "hands_touching_torso": near_torso,
        "detection_rate_touching_torso": round(near_torso_found / near_torso, 4) if near_torso else None,
        "hands_on_border": on_border,
        "detection_rate_on_border": round(on_border_found / on_border, 4) if on_border else None,
        "side_correct": round(side_ok / side_n, 4) if side_n else None,
        "false_hands_per_frame": round(false_hands / cfg.frames_per_run, 4),
        "centre_err_mm": _pct(centre),
        "centre_err_mm_1_3_to_1_7_m": _pct(centre_15),
        "centre_err_mm_constant_offset": _pct(rule),
        "centre_err_mm_constant_offset_1_3_to_1_7_m": _pct(rule_15),
        "orientation_err_deg": _pct(orient),
        "forearm_dir_err_deg": _pct(forearm),
        "posture": {name: {k: (round(v[0] / v[1], 4) if v[1] else None) for k, v in hits.items()}
                    for name, hits in posture_hits.items()},
        "posture_n": {k: v[1] for k, v in posture_hits["ours"].items()},
        "ms_per_frame": {"p50": round(float(np.median(total)), 3),
                         "p99": round(float(np.percentile(total, 99)), 3),
                         "stages_p50": {k: round(float(np.median(v)), 3) for k, v in stage.items()}},
    }


def evaluate(cfg: EvalConfig, out_dir: Path | None = None, progress=print,
             pixels: HandPixelModel | None = None) -> dict:
    """All runs (with the hand-pixel forest `pixels` vetoing candidates, when given);
    returns the JSON-ready result.
    """
    t0 = time.time()
    classifiers, centre_model, ranker = train_models(cfg, progress)
    sift_ms = _classifier_ms(classifiers["sift_bow_svm"], cfg)
    ours_ms = _classifier_ms(classifiers["ours"], cfg)
    runs, examples = [], []
    for res in cfg.resolutions:
        for mm in cfg.noises_mm:
            runs.append(run_one(res, mm, cfg, classifiers, centre_model,
                                examples=None if len(examples) >= 6 else examples, ranker=ranker,
                                pixels=pixels))
            if progress:
                r = runs[-1]
                progress(f"{res} {mm:g} mm: detection {r['detection_rate']}, centre "
                         f"{r['centre_err_mm']}, {r['ms_per_frame']['p50']} ms")
    out = {"runs": runs, "config": cfg.__dict__ | {"resolutions": list(cfg.resolutions),
                                                   "noises_mm": list(cfg.noises_mm)},
           "posture_ms_per_crop": {"sift_bow_svm": sift_ms, "ours": ours_ms},
           "posture_training": {k: v.meta for k, v in classifiers.items()},
           "centre_training": centre_model.meta, "ranker_training": ranker.meta,
           "hand_pixels": None if pixels is None else pixels.meta,
           "wall_s": round(time.time() - t0, 1)}
    if out_dir is not None and examples:
        from perception.draw import example_grid

        out_dir.mkdir(parents=True, exist_ok=True)
        example_grid(examples, out_dir / "perception_examples.png")
        out["examples_png"] = str(out_dir / "perception_examples.png")
    return out


def _classifier_ms(clf: PostureClassifier, cfg: EvalConfig) -> float:
    crops = list(tracked_crops([cfg.test_operator_start], 6, cfg.resolutions[0], seed=cfg.seed + 1))
    if not crops:
        return float("nan")
    t = time.perf_counter()
    for c in crops:
        if clf.method == "sift_bow_svm":
            clf.predict(c.amplitude)
        else:
            clf.predict(c.depth, c.amplitude)
    return round((time.perf_counter() - t) / len(crops) * 1e3, 3)


def markdown(res: dict) -> str:
    """A short table of the runs."""
    lines = ["| resolution | noise [mm] | detection: ranked / rules | centre p50 / p95 [mm] "
             "| at 1.3-1.7 m: learnt / constant offset, p95 [mm] | orientation p50 [deg] "
             "| palm / fist: SIFT-BoW-SVM | palm / fist: ours | palm / fist: ours, depth only "
             "| false hands / frame | ms p50 / p99 |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in res["runs"]:
        p = r["posture"]
        c15, r15 = r["centre_err_mm_1_3_to_1_7_m"], r["centre_err_mm_constant_offset_1_3_to_1_7_m"]
        lines.append(
            f"| {r['resolution']} | {r['noise_mm']:g} | {r['detection_rate']} / "
            f"{r.get('detection_rate_rules')} "
            f"| {r['centre_err_mm']['p50']} / {r['centre_err_mm']['p95']} "
            f"| {c15['p95']} / {r15['p95']} "
            f"| {r['orientation_err_deg']['p50']} "
            f"| {p['sift_bow_svm']['palm']} / {p['sift_bow_svm']['fist']} "
            f"| {p['ours']['palm']} / {p['ours']['fist']} "
            f"| {p['ours_depth_only']['palm']} / {p['ours_depth_only']['fist']} "
            f"| {r['false_hands_per_frame']} "
            f"| {r['ms_per_frame']['p50']} / {r['ms_per_frame']['p99']} |")
    return "\n".join(lines) + "\n"
