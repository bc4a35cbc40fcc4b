"""Classifying whole gesture performances (segments) from skeleton features.

A segment's per-frame features (both arms' angles, both hands relative to
the shoulders; with `features="arm+body"` also the whole body's motion,
`skeleton.body_features`) are resampled to `steps` instants and flattened,
with the spread of each feature over the segment; a standardised RBF SVM
classifies. Used for the real Kinect recordings, evaluated across persons.
Which feature set fits a vocabulary (arm gestures, or whole-body actions
such as walking and sitting down) is chosen on the training persons alone,
by cross-validation across them (`choose_features`).
"""

from __future__ import annotations

import numpy as np
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from perception.skeleton.recordings import Segment, body_features, skeleton_features

FEATURE_SETS = ("arm", "arm+body")
N_ARM = 14  # skeleton_features' columns; body_features' follow


def segment_vector(features: np.ndarray, steps: int = 12) -> np.ndarray:
    """Fixed-length vector of a (frames, k) feature sequence."""
    n = len(features)
    t = np.linspace(0, n - 1, steps)
    res = np.stack([np.interp(t, np.arange(n), features[:, k]) for k in range(features.shape[1])], 1)
    return np.concatenate([res.ravel(), features.std(0), np.ptp(features, 0)])


class _Vectors:
    """Each segment's per-frame features, computed once and shared by both feature sets."""

    def __init__(self):
        self._cache: dict[int, np.ndarray] = {}

    def __call__(self, segments: list[Segment], features: str) -> np.ndarray:
        if features not in FEATURE_SETS:
            raise ValueError(f"features must be one of {FEATURE_SETS}, got {features!r}")
        out = []
        for s in segments:
            F = self._cache.get(id(s.joints))
            if F is None:
                F = np.hstack([skeleton_features(s.joints), body_features(s.joints)])
                self._cache[id(s.joints)] = F
            out.append(segment_vector(F if features == "arm+body" else F[:, :N_ARM]))
        return np.array(out)


class SegmentClassifier:
    """SVM over resampled skeleton features."""

    def __init__(self, C: float = 10.0, features: str = "arm", vectors: _Vectors | None = None):
        self.model = make_pipeline(StandardScaler(), SVC(C=C, gamma="scale"))
        self.features = features
        self._vectors = vectors or _Vectors()

    def fit(self, segments: list[Segment]) -> SegmentClassifier:
        """Fit on labelled segments."""
        self.model.fit(self._vectors(segments, self.features), [s.label for s in segments])
        return self

    def predict(self, segments: list[Segment]) -> list[str]:
        """The label of each segment."""
        return list(self.model.predict(self._vectors(segments, self.features)))


def _person_folds(segments: list[Segment], k: int) -> list[set[str]]:
    persons = sorted({s.person for s in segments})
    return [set(persons[i::k]) for i in range(min(k, len(persons)))]


def choose_features(train: list[Segment], k: int = 3, vectors: _Vectors | None = None) -> dict:
    """Cross-validate each feature set across the training persons; the better one wins
    (ties keep the smaller set).
    """
    vectors = vectors or _Vectors()
    scores = {}
    for feats in FEATURE_SETS:
        ok = n = 0
        for fold in _person_folds(train, k):
            tr = [s for s in train if s.person not in fold]
            te = [s for s in train if s.person in fold]
            if not tr or not te or len({s.label for s in tr}) < 2:
                continue
            pred = SegmentClassifier(features=feats, vectors=vectors).fit(tr).predict(te)
            ok += sum(p == s.label for p, s in zip(pred, te))
            n += len(te)
        scores[feats] = round(ok / n, 4) if n else 0.0
    best = max(FEATURE_SETS, key=lambda f: (scores[f], -FEATURE_SETS.index(f)))
    return {"features": best, "inner_accuracy": scores}


def cross_person(segments: list[Segment], test_persons: set[str], features: str = "auto") -> dict:
    """Train on every other person, test on `test_persons`: accuracy and per-class recall.
    `features="auto"` picks the feature set by cross-validation on the training persons.
    """
    train = [s for s in segments if s.person not in test_persons]
    test = [s for s in segments if s.person in test_persons]
    vectors = _Vectors()
    choice = choose_features(train, vectors=vectors) if features == "auto" else \
        {"features": features, "inner_accuracy": None}
    clf = SegmentClassifier(features=choice["features"], vectors=vectors).fit(train)
    pred = np.array(clf.predict(test))
    y = np.array([s.label for s in test])
    return {"accuracy": round(float(np.mean(pred == y)), 4), "n_train": len(train), "n_test": len(test),
            "test_persons": sorted(test_persons), "features": choice,
            "per_class_recall": {c: round(float(np.mean(pred[y == c] == c)), 4) for c in sorted(set(y))}}
