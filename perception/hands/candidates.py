"""Which of the tracker's hand candidates are hands: a learnt ranking.

The tracker finds hand candidates at the ends of the body graph, on parts held
out before the body and on arms cut off it (`perception.hands.search`), and keeps
the two most likely, one per limb. `hand_search.choose` orders them by fixed
rules (ends of the body first, then by size, then by how far along the body).
The rules lose when an elbow, a thigh's stub or the other arm's forearm lies
farther along the body than a hand: on 2700 frames of 30 held-out operators
(224x171, 320x240 and 640x480 at 0, 5 and 10 mm of noise) 71 of 3600 visible
hands were missed, 28 of them while a candidate lay on the hand.

`CandidateModel` scores each candidate instead: gradient-boosted trees
(scikit-learn's HistGradientBoostingClassifier) on 20 numbers that the tracker
has at hand (`features`: whether the candidate ends the body, its area,
priority, distance along the body from the head, height and range against the
head's, pixel count, and `centre_model.geometry`), trained on the candidates of
synthetic training operators, a candidate within 6 cm of a true hand's centre
being a hand. On those frames 0.9803 -> 0.9881 of the hands were found and the
false hands fell 573 -> 541; the hand's shape (the posture features, 242 more
numbers) added nothing. The trees run in `tree_kernels` (~30 us a candidate, the
features ~35 us).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from perception.errors import PerceptionError
from perception.hands.centre import geometry
from perception.kernels import trees as tree_kernels
from perception.models.trees import FlatTreesModel

if TYPE_CHECKING:
    from perception.hands.types import Hand

MODEL_FORMAT = 3  # 2: the candidates include hands on the legs' band (`Hand.leg_band`);
# 3: stored as arrays + JSON (perception.models)
N_FEATURES = 20
HAND_RADIUS_M = 0.06  # a training candidate this close to a true hand's centre is a hand


def features(hand: Hand, head: np.ndarray, up: np.ndarray, top: float) -> np.ndarray:
    """The 20 numbers of one candidate (camera frame): ends the body (0/1), area [cm^2],
    priority, geodesic distance from the head [m] (-1: not on the body graph), height
    above the head point and distance from it [m], connected (0/1), the head's height
    above the floor [m], range beyond the head's [m], pixel count, and
    `centre_model.geometry` (10).
    """
    p = hand.p_camera
    dx, dy, dz = float(p[0] - head[0]), float(p[1] - head[1]), float(p[2] - head[2])
    up_d = dx * float(up[0]) + dy * float(up[1]) + dz * float(up[2])
    d_head = hand.d_head if math.isfinite(hand.d_head) else -1.0
    head_part = np.array([float(hand.terminal), hand.area_m2 * 1e4, float(hand.priority), d_head,
                          up_d, math.sqrt(dx * dx + dy * dy + dz * dz), float(hand.connected),
                          top, dz, float(len(hand.pixels[0]))])
    return np.concatenate([head_part, geometry(hand)])


@dataclass
class CandidateModel(FlatTreesModel):
    """Boosted trees scoring how likely a tracker candidate is a hand."""

    KIND: ClassVar[str] = "candidates"
    FORMAT: ClassVar[int] = MODEL_FORMAT

    max_iter: int = 200
    learning_rate: float = 0.1
    seed: int = 0
    meta: dict[str, Any] = field(default_factory=dict)

    def fit(self, X: np.ndarray, is_hand: np.ndarray) -> CandidateModel:
        """Train on candidates' `features` rows (n, 20) and whether each is a hand (n,)."""
        from sklearn.ensemble import HistGradientBoostingClassifier

        X = np.asarray(X, dtype=float)
        y = np.asarray(is_hand, dtype=bool)
        if X.ndim != 2 or X.shape[1] != N_FEATURES or len(y) != len(X):
            raise PerceptionError(f"candidate training needs (n, {N_FEATURES}) feature rows and "
                                  f"one label each: rows {X.shape}, labels {y.shape}")
        if len(y) < 20 or min(int(y.sum()), int((~y).sum())) < 5:
            raise PerceptionError(f"candidate training needs at least 20 candidates, 5 of each "
                                  f"kind: {int(y.sum())} hands, {int((~y).sum())} others")
        t0 = time.time()
        clf = HistGradientBoostingClassifier(max_iter=self.max_iter,
                                             learning_rate=self.learning_rate,
                                             early_stopping=False, random_state=self.seed).fit(X, y)
        self._flat = tree_kernels.flatten([clf])
        self._classifier = clf  # kept for comparison in tests; not saved
        self.meta.update(trained_on=len(y), hands=int(y.sum()), train_s=round(time.time() - t0, 2))
        return self

    def score(self, x: np.ndarray) -> float:
        """The log-odds that the candidate with `features` x is a hand."""
        if self._flat is None:
            raise PerceptionError("the candidate model is not trained; fit or load one")
        if len(x) != N_FEATURES:
            raise PerceptionError(f"the candidate model wants {N_FEATURES} features, got {len(x)}")
        return float(tree_kernels.predict(self._packed, x)[0])
