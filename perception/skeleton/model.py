"""A gesture vocabulary learnt from labelled skeleton recordings (the folder format).

Every few frames, the last `window_s` seconds of skeleton features (both arms'
angles, both hands relative to the shoulders; `perception.skeleton.recordings`) are
resampled to a fixed length and classified by a standardised RBF SVM into the
folder's labels plus `idle`. Frames get the label of the newest window that
ends at or before them. Saved with its feature version and class names; a
model of another feature version is refused.
"""

from __future__ import annotations

import time
from typing import ClassVar

import numpy as np
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from perception.errors import PerceptionError
from perception.models.base import StoredModel
from perception.models.numeric import RbfSvm, Standardizer, scale_gamma
from perception.skeleton.folder import Recording
from perception.skeleton.recordings import skeleton_features
from perception.skeleton.segments import segment_vector

FEATURE_VERSION = 1


class GestureModel(StoredModel):
    """Windowed skeleton-gesture classifier. Fitted: `scaler_`, `svm_`, `classes`."""

    KIND: ClassVar[str] = "gestures"
    FORMAT: ClassVar[int] = 1

    def __init__(self, window_s: float = 1.3, stride: int = 3, C: float = 10.0):
        self.window_s, self.stride, self.C = window_s, stride, C
        self.scaler_: Standardizer | None = None
        self.svm_: RbfSvm | None = None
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
        scaler = StandardScaler().fit(np.array(X))
        Z = scaler.transform(np.array(X))
        gamma = scale_gamma(Z)
        svc = SVC(C=self.C, gamma=gamma).fit(Z, y)
        self.scaler_, self.svm_ = Standardizer.of(scaler), RbfSvm.of(svc, gamma)
        self.classes = [str(c) for c in svc.classes_]  # sorted, as the SVM's class indices
        self.meta = {"windows": len(y), "recordings": len(recordings),
                     "train_s": round(time.time() - t0, 1)}
        return self

    def predict_frames(self, rec: Recording) -> np.ndarray:
        """A label per frame of a recording."""
        if self.svm_ is None:
            raise PerceptionError("the gesture model is not trained; fit or load one")
        feats = skeleton_features(rec.joints)
        wins = list(self._windows(rec, feats))
        out = np.full(len(rec.t_s), "idle", dtype=object)
        if not wins:
            return out
        labs = np.array(self.classes, dtype=object)[
            self.svm_.predict_index(self.scaler_(np.array([v for _, _, v in wins])))]
        ends = [e for _, e, _ in wins]
        for (e, lab), nxt in zip(zip(ends, labs), ends[1:] + [len(out)]):
            out[e:nxt] = lab
        return out

    # -- persistence (perception.models) ---------------------------------------------------------
    def _is_fitted(self) -> bool:
        return self.svm_ is not None

    def _classes(self) -> list[str]:
        return self.classes

    @classmethod
    def _requires(cls) -> dict[str, int]:
        return {"features": FEATURE_VERSION}

    def _to_arrays(self) -> dict[str, np.ndarray]:
        return {**self.scaler_.arrays("scaler"), **self.svm_.arrays("svm")}

    @classmethod
    def _from_arrays(cls, arrays: dict[str, np.ndarray], header: dict) -> GestureModel:
        m = cls(**header["params"])
        m.scaler_, m.svm_ = Standardizer.read(arrays, "scaler"), RbfSvm.read(arrays, "svm")
        m.classes, m.meta = list(header["classes"]), header["meta"]
        if len(m.classes) != len(m.svm_.n_support):
            raise ValueError(f"{len(m.classes)} classes for an SVM of {len(m.svm_.n_support)}")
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
