"""Assembly gestures from top-view depth, operators held out: offline confusion and online steps.

Offline: every held-out performance (tracked from rendered depth) classified
whole, in seed 3's Table 1 layout (recall, precision per gesture). Online:
held-out operators do the whole task (rest 0.5-1.5 s before each gesture);
a step is right when the recogniser calls it done, with its gesture, between
the gesture's start and 1.5 s after its end; the delay is from the gesture's
end to that call.
"""

from __future__ import annotations

import sys

import numpy as np


def online_steps(clf, operators: list[int], view=None) -> dict:
    """Step accuracy and detection delay of AssemblyRecognizer on whole task streams."""
    from perception.assembly.online import AssemblyRecognizer, score_steps
    from perception.synthetic.assembly_motion import TASK
    from perception.synthetic.human import Operator
    from perception.training.assembly_data import TopView, TopViewFeatures, task_stream

    view = view or TopView()
    ok = total = 0
    delays, per_op = [], {}
    for o in operators:
        feats = TopViewFeatures(view, seed=o)
        rec = AssemblyRecognizer(clf)
        spans: dict[int, list[int]] = {}
        calls: list[tuple[int, str, int]] = []
        for i, (style, lab, k, ql, qr) in enumerate(task_stream(o, 1, view)):
            f, _, _ = feats.frame(Operator(style.body), style.pose(ql, qr))
            e = rec.update(f)
            if lab != "none":
                spans.setdefault(k, [i, i])[1] = i
            if e.event in ("step_done", "skipped"):
                calls.append((i, e.gesture, k))
        truth = [(TASK[k], i0 / view.fps, i1 / view.fps) for k, (i0, i1) in spans.items()]
        good, d = score_steps(truth, [(i / view.fps, g) for i, g, _ in calls], 1.5)
        delays += d
        per_op[str(o)] = f"{good}/{len(spans)}"
        ok, total = ok + good, total + len(spans)
    d = np.array(delays) if delays else np.zeros(1)
    return {"step_accuracy": round(ok / max(total, 1), 4), "steps": total, "per_operator": per_op,
            "delay_s": {"p50": round(float(np.median(d)), 3), "max": round(float(d.max()), 3)}}


def assembly_depth(quick: bool = False) -> dict:
    """Train on rendered, tracked operators; test on others (offline and online)."""
    from tqdm import tqdm

    from perception.assembly.hmm import AssemblyClassifier, confusion
    from perception.training.assembly_data import TopView, depth_performances

    view = TopView()
    n_train, test_ops = (3, [100, 101]) if quick else (8, [100, 101, 102, 103])
    train = []
    for o in tqdm(range(n_train), desc="assembly train operators", file=sys.stderr):
        train += depth_performances(o, 2, view, any_speed=True)
    test = []
    for o in tqdm(test_ops, desc="assembly test operators", file=sys.stderr):
        test += depth_performances(o, 2, view)
    clf = AssemblyClassifier().fit(train)
    res = confusion(clf, test)
    res["online"] = online_steps(clf, test_ops, view)
    res["operators"] = {"train": n_train, "test": len(test_ops)}
    res["level"] = f"top-view depth {view.resolution} at {view.fps:g} Hz, rendered and tracked"
    return res
