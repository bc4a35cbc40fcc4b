"""Classifying whole gesture performances (segments) from skeleton features.

A segment's per-frame features (both arms' angles, both hands relative to
the shoulders) are resampled to `steps` instants and flattened, with the
spread of each feature over the segment; a standardised RBF SVM classifies.
Used for the real Kinect recordings, evaluated across persons.
"""

from __future__ import annotations

import numpy as np
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from perception.skeleton import Segment, skeleton_features


def segment_vector(features: np.ndarray, steps: int = 12) -> np.ndarray:
    """Fixed-length vector of a (frames, k) feature sequence."""
    n = len(features)
    t = np.linspace(0, n - 1, steps)
    res = np.stack([np.interp(t, np.arange(n), features[:, k]) for k in range(features.shape[1])], 1)
    return np.concatenate([res.ravel(), features.std(0), np.ptp(features, 0)])


class SegmentClassifier:
    """SVM over resampled skeleton features."""

    def __init__(self, C: float = 10.0):
        self.model = make_pipeline(StandardScaler(), SVC(C=C, gamma="scale"))

    def fit(self, segments: list[Segment]) -> SegmentClassifier:
        X = np.array([segment_vector(skeleton_features(s.joints)) for s in segments])
        self.model.fit(X, [s.label for s in segments])
        return self

    def predict(self, segments: list[Segment]) -> list[str]:
        X = np.array([segment_vector(skeleton_features(s.joints)) for s in segments])
        return list(self.model.predict(X))


def cross_person(segments: list[Segment], test_persons: set[str]) -> dict:
    """Train on every other person, test on `test_persons`: accuracy and per-class recall."""
    train = [s for s in segments if s.person not in test_persons]
    test = [s for s in segments if s.person in test_persons]
    clf = SegmentClassifier().fit(train)
    pred = np.array(clf.predict(test))
    y = np.array([s.label for s in test])
    return {"accuracy": round(float(np.mean(pred == y)), 4), "n_train": len(train), "n_test": len(test),
            "test_persons": sorted(test_persons),
            "per_class_recall": {c: round(float(np.mean(pred[y == c] == c)), 4) for c in sorted(set(y))}}
