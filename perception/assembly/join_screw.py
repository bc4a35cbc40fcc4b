"""Join (G3) or screw (G4)? A second look at the two gestures the HMMs confuse.

A screwing is a join with a to-and-fro of the right forearm in the middle. Over
a whole window the k-means symbols of the two look alike, and a slow
operator's join scores as a screwing. What tells them apart is how much the
hands travel for how far they go: out and back is a path about twice the
excursion, a to-and-fro adds to the path and not to the excursion. Per hand
(route ends, smoothed over 3 frames): log(path / (2 x largest excursion)),
plus log(frames); a logistic regression fitted on the training performances.
Measured on 8 rendered operators tracked from depth: the right hand's ratio
is 1.0-2.8 for joins, 2.4-5.6 for screwings.
"""

from __future__ import annotations

import numpy as np
from sklearn.linear_model import LogisticRegression

from perception.models.numeric import Logistic

RIGHT, LEFT = np.r_[33:36], np.r_[15:18]  # hand ends of the two routes in the 36-number feature


def _travel_ratio(frames: np.ndarray, idx: np.ndarray, k: int = 3) -> float:
    h = frames[:, idx]
    if len(h) > k:
        kern = np.ones(k) / k
        h = np.stack([np.convolve(h[:, j], kern, mode="valid") for j in range(3)], axis=1)
    path = float(np.sum(np.linalg.norm(np.diff(h, axis=0), axis=1)))
    excursion = float(np.max(np.linalg.norm(h - h[0], axis=1))) if len(h) else 0.0
    return max(path, 1e-3) / max(2.0 * excursion, 1e-3)


def join_screw_features(frames: np.ndarray) -> np.ndarray:
    """[log travel ratio right, log travel ratio left, log frames] of one window."""
    f = np.asarray(frames, dtype=float)
    return np.array([np.log(_travel_ratio(f, RIGHT)), np.log(_travel_ratio(f, LEFT)),
                     np.log(max(len(f), 1))])


class JoinScrew:
    """P(screw | a window that is a join or a screw)."""

    def fit(self, performances: list[tuple[str, np.ndarray]]) -> JoinScrew:
        """Fit the logistic regression on the G3 and G4 performances [(label, frames)]."""
        pairs = [(lab, f) for lab, f in performances if lab in ("G3", "G4")]
        labels = {lab for lab, _ in pairs}
        if labels != {"G3", "G4"}:
            raise ValueError(f"JoinScrew needs G3 and G4 performances, got {sorted(labels)}")
        X = np.array([join_screw_features(f) for _, f in pairs])
        y = np.array([lab == "G4" for lab, _ in pairs], dtype=int)
        self.model = Logistic.of(LogisticRegression(C=1.0).fit(X, y))
        return self

    def p_screw(self, frames: np.ndarray) -> float:
        """P(screw) of one window of 36-number features."""
        return float(self.model.proba(join_screw_features(frames)[None])[0, 1])
