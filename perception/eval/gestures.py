"""`gesturearm eval gestures`: the five-state classifier across operators, real Kinect data
across persons.

Five-state (`five_state`): through depth. Operators are rendered in front of
the ToF camera, tracked, and their arm angles estimated by the particle
filter; 32 train the MLP, 16 the RBF network, 32 others test. `ours`
(`five_state.OURS`: a 30-frame window, 8 frames of look-ahead, speed-warped
copies, 5 MLPs, the balanced decision rule) learns from all 48 training
operators; `ours_unbalanced` is the same MLPs deciding by the plain posterior. Rates per class
in the layout of the seed's Table II: tp = the class's frames labelled as it
(recall), fp = other frames labelled as it (over all other frames), fn = 1 -
tp; with and without the RBF feedback, raw and debounced (majority of 5 in 7;
a null keeps the previous label). `five_state_skeleton`: the same classifier
on the joint-angle level (synthetic truth plus 3 deg noise; operators 0-19
MLP, 20-29 RBF, 100-119 test), where it shows what the angles' errors cost.
Real: segment classification (skeleton features, RBF SVM) with folds of
persons held out: MSRC-12 (4 gestures, 12 persons), UTKinect (10 actions, and
the arm-only ones: waveHands, push, pull, clapHands, throw).
"""

from __future__ import annotations

import copy
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from perception.gestures.five_state import (
    OURS,
    ClassLabelFilter,
    FiveStateClassifier,
    FiveStateConfig,
    lagged,
)
from perception.skeleton.segments import cross_person
from perception.synthetic.gesture_motion import STATES, operator_sequences

ARM_ACTIONS = ("waveHands", "push", "pull", "clapHands", "throw")
LOOK_AHEAD = 5  # frames (167 ms at 30 fps): the look-ahead variant's `lag`


def _rates(y: np.ndarray, p: np.ndarray) -> dict:
    out = {}
    for i, s in enumerate(STATES):
        tp = float(np.mean(p[y == i] == i)) if np.any(y == i) else None
        fp = float(np.mean(p[y != i] == i)) if np.any(y != i) else None
        out[s] = {"tp": round(tp, 4), "fp": round(fp, 4), "fn": round(1 - tp, 4)}
    return out


def late_oracle_tp(seqs, lags=(1, 2, 3)) -> dict:
    """Per-class TP of an oracle that knows every frame's true state but reports it `lag`
    frames late: the ceiling of a causal classifier that needs `lag` frames of motion to
    see a change (the short preparation and retraction phases bound it the most).
    """
    y = np.concatenate([lab for _, lab in seqs])
    out = {}
    for lag in lags:
        p = np.concatenate([lagged(lab, lag) for _, lab in seqs])
        out[str(lag)] = {s: r["tp"] for s, r in _rates(y, p).items()}
    return out


def tolerant_rates(labels: list[np.ndarray], pred: np.ndarray, tol: int) -> dict:
    """`_rates` with a boundary tolerance of `tol` frames: a frame within `tol` frames of a
    change of the true state counts as right when its label is one the truth holds within
    `tol` frames of it (the way temporal segmentations are scored when the boundary itself
    is uncertain: here a min-jerk phase begins and ends at rest). Elsewhere as `_rates`.
    """
    y = np.concatenate(labels)
    ok = np.zeros(len(y), bool)
    off = 0
    for lab in labels:
        n = len(lab)
        for d in range(-tol, tol + 1):
            ok[off:off + n] |= pred[off:off + n] == lab[np.clip(np.arange(n) + d, 0, n - 1)]
        off += n
    return _rates(y, np.where(ok, y, pred))


def _online(clf, seqs, debounce=None) -> np.ndarray:
    """Frame labels of each sequence run online (a debounced null keeps the previous label)."""
    if debounce is None:
        return np.concatenate([clf.predict_sequence(q) for q, _ in seqs])
    out = []
    for q, _ in seqs:
        clf.reset()
        filt, state = ClassLabelFilter(*debounce), 0
        for a in q:
            got = filt(clf.update(a)[0])
            state = STATES.index(got) if got is not None else state
            out.append(state)
    return np.array(out)


def five_state_depth(quick: bool = False) -> dict:
    """The five-state classifier on arm angles measured through depth (held-out operators).

    Operators are rendered in front of the 224x171 ToF camera with 5 mm noise, tracked, and
    their right arm's angles estimated by the particle filter; the classifier is trained on
    those of training operators and scored on operators never seen. Also: the angle errors of
    the particle filter and of the analytic arm against the renderer's truth, and their cost.
    """
    from perception.training.arm_gesture_data import angle_errors_deg, depth_gesture_set, filled

    n_a, n_b, n_t = (4, 2, 2) if quick else (32, 16, 32)
    ops = list(range(n_a + n_b)) + list(range(500, 500 + n_t))
    seqs = depth_gesture_set(ops, n_gestures=3 if quick else 6)
    train_a = [(filled(s.q_pf), s.labels) for s in seqs[:n_a]]
    train_b = [(filled(s.q_pf), s.labels) for s in seqs[n_a:n_a + n_b]]
    test_s = seqs[n_a + n_b:]
    test = [(filled(s.q_pf), s.labels) for s in test_s]
    y = np.concatenate([lab for _, lab in test])
    res = {}
    for name, fb in (("with_rbf", True), ("without_rbf", False)):
        clf = FiveStateClassifier(FiveStateConfig(feedback=fb)).fit(train_a, train_b if fb else None)
        p = _online(clf, test)
        res[name] = _rates(y, p)
        res[name + "_debounced"] = _rates(y, _online(clf, test, (7, 5)))
        if fb:
            res["with_rbf_boundary_tolerance"] = {
                str(t): tolerant_rates([lab for _, lab in test], p, t) for t in (1, 2)}
    # the same, saying each frame's state LOOK_AHEAD frames later (scored against that frame)
    y_lag = np.concatenate([lagged(lab, LOOK_AHEAD) for _, lab in test])
    res["look_ahead_frames"] = LOOK_AHEAD
    for name, fb in (("with_rbf", True), ("without_rbf", False)):
        clf = FiveStateClassifier(FiveStateConfig(feedback=fb, lag=LOOK_AHEAD)).fit(
            train_a, train_b if fb else None)
        p = _online(clf, test)
        res[name + "_look_ahead"] = _rates(y_lag, p)
        if fb:
            res["with_rbf_look_ahead_boundary_tolerance"] = {
                str(t): tolerant_rates([lagged(lab, LOOK_AHEAD) for _, lab in test], p, t)
                for t in (1, 2)}
    # ours: every training operator, a longer window, more look-ahead, an ensemble
    clf = FiveStateClassifier(OURS).fit(train_a + train_b)
    p = _online(clf, test)
    y_ours = [lagged(lab, OURS.lag) for _, lab in test]
    res["ours"] = _rates(np.concatenate(y_ours), p)
    res["ours_boundary_tolerance"] = {str(t): tolerant_rates(y_ours, p, t) for t in (1, 2)}
    # the same MLPs deciding by the plain posterior (the balanced rule's effect)
    plain = copy.copy(clf)
    plain.config = replace(OURS, balanced=False)
    res["ours_unbalanced"] = _rates(np.concatenate(y_ours), _online(plain, test))
    res["ours_config"] = {"look_ahead_frames": OURS.lag, "history_frames": OURS.history,
                          "step": OURS.step, "hidden": list(OURS.hidden), "ensemble": OURS.ensemble,
                          "speeds": list(OURS.speeds), "feedback": OURS.feedback,
                          "balanced": OURS.balanced,
                          "training_operators": n_a + n_b}
    res["ours_ms_per_frame"] = _update_ms(clf, test[0][0])
    res["late_oracle_tp"] = late_oracle_tp(test)
    pf_ms = np.concatenate([s.pf_ms for s in test_s])
    res["arm_angles_deg"] = {"particle_filter": angle_errors_deg(test_s, "q_pf"),
                             "particle_filter_orientation_hmm": angle_errors_deg(test_s, "q_pf_hmm"),
                             "analytic": angle_errors_deg(test_s, "q_analytic")}
    res["turning"] = turning_arm_angles(list(range(500, 501 if quick else 504)))
    res["particle_filter_ms"] = {"p50": round(float(np.median(pf_ms)), 3),
                                 "p99": round(float(np.percentile(pf_ms, 99)), 3)}
    an_ms = np.concatenate([s.analytic_ms for s in test_s])
    an_ms = an_ms[np.isfinite(an_ms)]
    res["analytic_ms"] = {"p50": round(float(np.median(an_ms)), 3),
                          "p99": round(float(np.percentile(an_ms, 99)), 3)} if an_ms.size else None
    res["hand_detected"] = round(float(np.mean(np.concatenate([s.detected for s in test_s]))), 4)
    res["operators"] = {"mlp": n_a, "rbf": n_b, "test": n_t}
    res["level"] = "front view 224x171, 5 mm ToF noise, tracked, particle-filter angles"
    return res


def turning_arm_angles(operators: list[int], turn_deg: float = 40.0) -> dict:
    """Arm angles of operators who turn to and fro by up to `turn_deg` while gesturing: the
    particle filter on a body facing the camera against the one on the orientation HMM's
    heading, and the HMM's heading error.
    """
    from perception.training.arm_gesture_data import angle_errors_deg, depth_gesture_set

    seqs = depth_gesture_set(operators, n_gestures=3, turn_deg=turn_deg)
    err = np.concatenate([s.heading_err_deg for s in seqs])
    err = err[np.isfinite(err)]
    return {"turn_deg": turn_deg, "operators": len(operators),
            "facing_camera": angle_errors_deg(seqs, "q_pf"),
            "orientation_hmm": angle_errors_deg(seqs, "q_pf_hmm"),
            "heading_err_deg": {"p50": round(float(np.median(err)), 1),
                                "p95": round(float(np.percentile(err, 95)), 1)}}


def _update_ms(clf: FiveStateClassifier, angles: np.ndarray, n: int = 600) -> dict:
    """p50 / p99 of one online `update` [ms] over the first `n` frames of a sequence."""
    t = []
    clf.reset()
    for a in angles[:n]:
        t0 = time.perf_counter()
        clf.update(a)
        t.append((time.perf_counter() - t0) * 1e3)
    return {"p50": round(float(np.median(t)), 4), "p99": round(float(np.percentile(t, 99)), 4)}


def five_state(quick: bool = False) -> dict:
    """The five-state classifier with and without RBF feedback on held-out operators."""
    n_a, n_b, n_t = (6, 4, 4) if quick else (20, 10, 20)
    train_a = [s for o in range(n_a) for s in operator_sequences(o)]
    train_b = [s for o in range(n_a, n_a + n_b) for s in operator_sequences(o)]
    test = [s for o in range(100, 100 + n_t) for s in operator_sequences(o)]
    y = np.concatenate([lab for _, lab in test])
    res, clfs = {}, {}
    for name, fb in (("with_rbf", True), ("without_rbf", False)):
        clf = FiveStateClassifier(FiveStateConfig(feedback=fb)).fit(train_a, train_b if fb else None)
        clfs[name] = clf
        p = np.concatenate([clf.predict_sequence(q) for q, _ in test])
        res[name] = _rates(y, p)
        res[name]["_accuracy"] = round(float(np.mean(p == y)), 4)
    # the debounced output of the RBF model (null counts as a miss)
    clf = clfs["with_rbf"]
    pf = []
    for q, _ in test:
        clf.reset()
        filt = ClassLabelFilter(5, 3)
        for a in q:
            lab = filt(clf.update(a)[0])
            pf.append(STATES.index(lab) if lab is not None else -1)
    res["with_rbf_debounced"] = _rates(y, np.array(pf))
    res["ms_per_frame"] = _update_ms(clf, test[0][0])
    res["operators"] = {"mlp": n_a, "rbf": n_b, "test": n_t}
    return res


def _folds(segments, k: int) -> dict:
    persons = sorted({s.person for s in segments})
    folds = [set(persons[i::k]) for i in range(k)]
    runs = [cross_person(segments, f) for f in folds]
    n = sum(r["n_test"] for r in runs)
    acc = sum(r["accuracy"] * r["n_test"] for r in runs) / n
    return {"accuracy": round(acc, 4), "folds": runs}


def real(data_root: Path) -> dict:
    """Cross-person accuracies on the shared MSRC-12 and UTKinect recordings."""
    from perception.skeleton.recordings import read_msrc12, read_utkinect

    out = {}
    msrc = data_root / "msrc12"
    if msrc.is_dir():
        out["msrc12"] = _folds(read_msrc12(msrc), 3)
    utk = data_root / "utkinect"
    if utk.is_dir():
        segs = read_utkinect(utk)
        out["utkinect_all_10"] = _folds(segs, 3)
        out["utkinect_arm_actions"] = _folds([s for s in segs if s.label in ARM_ACTIONS], 3)
    if not out:
        out["note"] = f"no real recordings under {data_root}"
    return out


def assembly(quick: bool = False) -> dict:
    """k-means (K = 20) + one discrete HMM per gesture, operators held out (skeleton level)."""
    from perception.assembly.hmm import AssemblyClassifier, confusion
    from perception.synthetic.assembly_motion import operator_performances

    n_train, n_test = (4, 3) if quick else (12, 10)
    train = [p for o in range(n_train) for p in operator_performances(o)]
    test = [p for o in range(100, 100 + n_test) for p in operator_performances(o)]
    res = confusion(AssemblyClassifier().fit(train), test)
    res["operators"] = {"train": n_train, "test": n_test}
    res["level"] = "routes from the body model's joints + 5 mm noise, not yet from top-view depth"
    return res


def evaluate(data_root: Path, quick: bool = False) -> dict:
    """Every gesture evaluation: the result of `gesturearm eval gestures`."""
    fs = five_state(quick)
    fd = five_state_depth(quick)
    r = real(data_root)
    asm = assembly(quick)
    from perception.eval.assembly import assembly_depth

    asm_depth = assembly_depth(quick)
    keys = ("with_rbf", "without_rbf", "with_rbf_debounced", "without_rbf_debounced",
            "with_rbf_look_ahead", "without_rbf_look_ahead", "ours", "ours_unbalanced")
    return {"five_state": {k: fd[k] for k in keys},
            "five_state_depth": fd,
            "five_state_skeleton": {k: fs[k] for k in ("with_rbf", "without_rbf", "with_rbf_debounced")},
            "ms_per_frame": fs["ms_per_frame"], "ms_per_frame_ours": fd["ours_ms_per_frame"],
            "five_state_operators": fd["operators"],
            "five_state_skeleton_operators": fs["operators"],
            "real": {k: (v["accuracy"] if isinstance(v, dict) else v) for k, v in r.items()},
            "real_detail": r,
            "assembly": {k: asm_depth[k] for k in ("accuracy", "recall", "precision")},
            "assembly_depth": asm_depth, "assembly_skeleton": asm}


def markdown(res: dict) -> str:
    """The evaluation as markdown tables (seed 1's Table II, seed 3's Table 1)."""
    fd = res["five_state_depth"]
    lines = [f"five-state classifier, {fd['level']}, operators held out:", "",
             "| state | TP with RBF | FP with RBF | TP without | FP without | TP without, debounced | "
             f"FP without, debounced | TP / FP {fd['look_ahead_frames']} frames late, RBF | "
             f"TP / FP ours ({fd['ours_config']['look_ahead_frames']} frames late) | "
             "TP / FP ours, plain posterior | TP skeleton level (RBF) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    fs, sk = res["five_state"], res["five_state_skeleton"]
    for s in STATES:
        a, b, c = fs["with_rbf"][s], fs["without_rbf"][s], fs["without_rbf_debounced"][s]
        d, o, u = fs["with_rbf_look_ahead"][s], fs["ours"][s], fs["ours_unbalanced"][s]
        lines.append(f"| {s} | {a['tp']} | {a['fp']} | {b['tp']} | {b['fp']} | {c['tp']} | {c['fp']} "
                     f"| {d['tp']} / {d['fp']} | {o['tp']} / {o['fp']} | {u['tp']} / {u['fp']} "
                     f"| {sk['with_rbf'][s]['tp']} |")
    oc = fd["ours_config"]
    lines += ["", f"ours: {oc['history_frames']}-frame window read every {oc['step']} frames, "
              f"{oc['look_ahead_frames']} frames of look-ahead, {oc['ensemble']} MLPs "
              f"{'x'.join(map(str, oc['hidden']))} averaged, no feedback, "
              f"{'posterior / training share (balanced rule)' if oc['balanced'] else 'plain posterior'}, "
              "also trained at "
              f"{', '.join(map(str, oc['speeds']))} times the speed, "
              f"{oc['training_operators']} training operators; "
              f"{res['ms_per_frame_ours']['p50']} ms per frame (p50)"]
    tols = (fd["with_rbf_boundary_tolerance"], fd["with_rbf_look_ahead_boundary_tolerance"],
            fd["ours_boundary_tolerance"])
    la = fd["look_ahead_frames"]
    lines += ["", "a frame within 1 or 2 frames of a true change right when its label is "
              "one the truth holds that near (boundary tolerance), TP / FP", "",
              "| state | RBF online, 1 frame | RBF online, 2 frames | "
              f"RBF {la} frames late, 1 frame | RBF {la} frames late, 2 frames | ours, 1 frame | "
              "ours, 2 frames |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    lines += [f"| {s} | " + " | ".join(f"{t[k][s]['tp']} / {t[k][s]['fp']}" for t in tols
                                      for k in ("1", "2")) + " |" for s in STATES]
    late = fd["late_oracle_tp"]
    lines += ["", "ceiling: TP of the true states reported late (a causal classifier's latency)", "",
              "| state | " + " | ".join(f"{k} frame{'s' if k != '1' else ''} late" for k in late) + " |",
              "| --- |" + " --- |" * len(late)]
    lines += [f"| {s} | " + " | ".join(str(late[k][s]) for k in late) + " |" for s in STATES]
    pf, an = fd["arm_angles_deg"]["particle_filter"], fd["arm_angles_deg"]["analytic"]
    lines += ["", "| arm angles vs truth [deg] p50 / p95 | q1 | q2 | q3 | q4 | frames with angles |",
              "| --- | --- | --- | --- | --- | --- |"]
    hm, tu = fd["arm_angles_deg"]["particle_filter_orientation_hmm"], fd["turning"]
    rows = (("particle filter", pf), ("particle filter, orientation HMM", hm),
            ("analytic (lowest elbow)", an),
            (f"turning +-{tu['turn_deg']:g} deg: particle filter, facing the camera", tu["facing_camera"]),
            (f"turning +-{tu['turn_deg']:g} deg: particle filter, orientation HMM", tu["orientation_hmm"]))
    for name, e in rows:
        lines.append(f"| {name} | " + " | ".join(f"{e[k]['p50']} / {e[k]['p95']}" for k in
                                                 ("q1", "q2", "q3", "q4")) + f" | {e['coverage']} |")
    lines.append(f"\nparticle filter: {fd['particle_filter_ms']['p50']} ms per frame (p50), "
                 f"{fd['particle_filter_ms']['p99']} ms p99; analytic: {fd['analytic_ms']}; the HMM's "
                 f"heading error on the turning operators p50 / p95 {tu['heading_err_deg']['p50']} / "
                 f"{tu['heading_err_deg']['p95']} deg")
    lines += ["", "| real data (persons held out) | accuracy |", "| --- | --- |"]
    for k, v in res["real"].items():
        lines.append(f"| {k} | {v} |")
    a, sk = res["assembly_depth"], res["assembly_skeleton"]
    on = a["online"]
    lines += ["", f"assembly (k-means + HMM, operators held out, {a['level']}): accuracy "
              f"{a['accuracy']} (skeleton level: {sk['accuracy']}); online, whole task: "
              f"{on['step_accuracy']} of {on['steps']} steps, delay p50 {on['delay_s']['p50']} s",
              "", "| gesture | recall | precision |", "| --- | --- | --- |"]
    lines += [f"| {g} | {a['recall'][g]} | {a['precision'][g]} |" for g in a["recall"]]
    lines.append(f"\nfive-state classification: {res['ms_per_frame']['p50']} ms per frame (p50)\n")
    return "\n".join(lines)
