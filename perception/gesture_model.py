"""A gesture vocabulary learnt from labelled skeleton recordings (the folder format).

Every few frames, the last `window_s` seconds of skeleton features (both arms'
angles, both hands relative to the shoulders; `perception.skeleton`) are
resampled to a fixed length and classified by a standardised RBF SVM into the
folder's labels plus `idle`. Frames get the label of the newest window that
ends at or before them. Saved with its feature version and class names; a
model of another feature version is refused.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from perception.errors import PerceptionError, read_model_file
from perception.gesture_folder import Recording
from perception.segment_classifier import segment_vector
from perception.skeleton import skeleton_features

FEATURE_VERSION = 1


class GestureModel:
    """Windowed skeleton-gesture classifier."""

    def __init__(self, window_s: float = 1.3, stride: int = 3, C: float = 10.0):
        self.window_s, self.stride, self.C = window_s, stride, C
        self.model = None
        self.classes: list[str] = []
        self.meta: dict = {}

    def _windows(self, rec: Recording, feats: np.ndarray):
        t = rec.t_s
        for end in range(0, len(t), self.stride):
            start = int(np.searchsorted(t, t[end] - self.window_s))
            if end - start >= 4:
                yield start, end, segment_vector(feats[start:end + 1])

    def fit(self, recordings: list[Recording], progress=None) -> GestureModel:
        """Fit on labelled recordings; `progress` wraps the recording iterator."""
        t0 = time.time()
        X, y = [], []
        it = progress(recordings) if progress else recordings
        for rec in it:
            feats = skeleton_features(rec.joints)
            for start, end, v in self._windows(rec, feats):
                lab = rec.labels[end]
                # a window is an example of the gesture its newest frame is in; an idle one
                # must not touch any gesture (those half-way windows are ambiguous)
                if lab == "idle" and np.any(rec.labels[start:end + 1] != "idle"):
                    continue
                X.append(v)
                y.append(lab)
        if len(set(y)) < 2:
            raise PerceptionError("gesture training needs at least two labels (idle counts)")
        self.model = make_pipeline(StandardScaler(), SVC(C=self.C, gamma="scale"))
        self.model.fit(np.array(X), y)
        self.classes = sorted(set(y))
        self.meta = {"windows": len(y), "recordings": len(recordings),
                     "train_s": round(time.time() - t0, 1)}
        return self

    def predict_frames(self, rec: Recording) -> np.ndarray:
        """A label per frame of a recording."""
        if self.model is None:
            raise PerceptionError("the gesture model is not trained; fit or load one")
        feats = skeleton_features(rec.joints)
        wins = list(self._windows(rec, feats))
        out = np.full(len(rec.t_s), "idle", dtype=object)
        if not wins:
            return out
        labs = self.model.predict(np.array([v for _, _, v in wins]))
        ends = [e for _, e, _ in wins]
        for (e, lab), nxt in zip(zip(ends, labs), ends[1:] + [len(out)]):
            out[e:nxt] = lab
        return out

    def save(self, path: Path) -> None:
        """Save with its feature version and class names (joblib)."""
        import joblib

        Path(path).parent.mkdir(parents=True, exist_ok=True)
        joblib.dump({"kind": "gestures", "feature_version": FEATURE_VERSION, "classes": self.classes,
                     "window_s": self.window_s, "stride": self.stride, "C": self.C,
                     "meta": self.meta, "model": self.model}, path)

    @classmethod
    def load(cls, path: Path) -> GestureModel:
        """Load a saved model; refused when its feature version is not this code's."""
        d = read_model_file(path, "gestures", "gesture")
        if d.get("feature_version") != FEATURE_VERSION:
            raise PerceptionError(f"{path} was trained on feature version {d.get('feature_version')}; "
                                  f"this build computes version {FEATURE_VERSION}: retrain it")
        m = cls(d["window_s"], d["stride"], d["C"])
        m.model, m.classes, m.meta = d["model"], list(d["classes"]), d["meta"]
        return m


def evaluate_folder(model: GestureModel, recordings: list[Recording]) -> dict:
    """frame_accuracy, segment_accuracy and per-class frame counts {tp, fp, fn}."""
    y_all, p_all, seg_hits, seg_n = [], [], 0, 0
    per: dict[str, dict[str, int]] = {}
    for rec in recordings:
        pred = model.predict_frames(rec)
        y_all.append(rec.labels)
        p_all.append(pred)
        lab = rec.labels
        # segments: maximal runs of one non-idle label
        i = 0
        while i < len(lab):
            j = i
            while j < len(lab) and lab[j] == lab[i]:
                j += 1
            if lab[i] != "idle":
                vals, counts = np.unique(pred[i:j], return_counts=True)
                seg_hits += vals[np.argmax(counts)] == lab[i]
                seg_n += 1
            i = j
    y, p = np.concatenate(y_all), np.concatenate(p_all)
    for c in sorted(set(y) | set(p)):
        per[c] = {"tp": int(np.sum((y == c) & (p == c))), "fp": int(np.sum((y != c) & (p == c))),
                  "fn": int(np.sum((y == c) & (p != c)))}
    return {"frame_accuracy": round(float(np.mean(y == p)), 4),
            "segment_accuracy": round(seg_hits / seg_n, 4) if seg_n else None,
            "segments": seg_n, "frames": int(len(y)), "per_class": per}
