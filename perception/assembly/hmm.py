"""The assembly seed's classifier: route features -> k-means symbols -> one discrete HMM per gesture.

Each frame's 36-number feature (two head->hand routes, 6 points each) is
quantised by k-means (K = 20) into a symbol; one CategoricalHMM per gesture
(hmmlearn) scores a window of symbols; the best gesture wins unless its
log-likelihood per frame is below the rejection threshold (then "none"),
set from the training performances, or unless it explains the window hardly
better than the no-gesture model does: a half-made or aborted move scores
about alike under every model, a real gesture far better under its own
(`none_margin_per_frame`, also set from training). A join and a screw are
then told apart by how far the hands travel for how far they go
(`perception.assembly.join_screw`), which the symbols lose.
"""

from __future__ import annotations

import warnings
from typing import ClassVar

import numpy as np
from hmmlearn.hmm import CategoricalHMM
from sklearn.cluster import KMeans

from bridge.messages import ASSEMBLY_STEPS as GESTURES
from perception.assembly.join_screw import JoinScrew
from perception.models.base import StoredModel
from perception.models.numeric import DiscreteHmm, Logistic, Nearest

FEATURE_VERSION = 5  # 2: top-view depth routes in the operator's frame / head height;
# 3: + the join/screw separator; 4: + the margin over the no-gesture model;
# 5: the tracker keeps the image parts cut off the body (edge-on hands)


class AssemblyClassifier(StoredModel):
    """k-means + per-gesture discrete HMMs.

    Fitted: `km` (the k-means symbols), `hmms` (one per gesture, and "none"),
    `reject_per_frame` and `none_margin_per_frame` (the rejection thresholds),
    `join_screw`, `rest_ends` and `mean_frames` (for online segmentation).
    """

    KIND: ClassVar[str] = "assembly"
    FORMAT: ClassVar[int] = 1

    def __init__(self, k: int = 20, states: int = 4, seed: int = 0):
        self.k, self.states, self.seed = k, states, seed
        self.meta: dict = {}
        self.hmms: dict[str, DiscreteHmm] = {}

    def fit(self, performances: list[tuple[str, np.ndarray]]) -> AssemblyClassifier:
        """Fit k-means and one HMM per label on [(label, features (n, 36))]."""
        X = np.vstack([f for _, f in performances])
        self.km = Nearest.of(KMeans(self.k, n_init=4, random_state=self.seed).fit(X))
        self.hmms = {}
        rest = [f for lab, f in performances if lab == "none"]
        # where the hands rest between gestures (the two route ends), for online segmentation
        self.rest_ends = (np.median(np.vstack(rest)[:, np.r_[15:18, 33:36]], axis=0)
                          if rest else None)
        self.mean_frames = {g: float(np.mean([len(f) for lab, f in performances if lab == g]))
                            for g in GESTURES if any(lab == g for lab, _ in performances)}
        scores = []
        for g in (*GESTURES, "none"):  # "none": stretches of no gesture, when given
            seqs = [self.km.predict(f) for lab, f in performances if lab == g]
            if not seqs:
                continue
            m = CategoricalHMM(self.states, n_features=self.k, n_iter=60, random_state=self.seed,
                               init_params="ste", emissionprob_prior=1.01)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m.fit(np.concatenate(seqs)[:, None], [len(s) for s in seqs])
            self.hmms[g] = DiscreteHmm.of(m)
        margins = []
        for lab, f in performances:
            if lab in GESTURES:
                s = self._score(self.km.predict(f))
                scores.append(s[lab])
                if "none" in s:
                    margins.append(s[lab] - s["none"])
        # reject a window scoring below every training performance's own model, with margin
        self.reject_per_frame = float(np.percentile(scores, 1)) - 0.5
        # and one its best gesture explains less than a quarter as much better than "none"
        # per frame as the training gestures' 1st percentile did (no "none" data: no test)
        self.none_margin_per_frame = 0.25 * float(np.percentile(margins, 1)) if margins else None
        labels = {lab for lab, _ in performances}
        self.join_screw = JoinScrew().fit(performances) if {"G3", "G4"} <= labels else None
        return self

    def join_or_screw(self, features: np.ndarray, prior_log_odds: float = 0.0) -> tuple[str, float]:
        """For a window the HMMs call G3 or G4: which of the two, and its probability.
        `prior_log_odds` favours the screw (> 0) or the join (< 0), e.g. the task's order.
        """
        p = self.join_screw.p_screw(features)
        lo = np.log(max(p, 1e-9) / max(1 - p, 1e-9)) + prior_log_odds
        p = float(1.0 / (1.0 + np.exp(-lo)))
        return ("G4", p) if p >= 0.5 else ("G3", 1.0 - p)

    def is_gesture(self, label: str, scores: dict[str, float]) -> bool:
        """Whether a window its per-frame log-likelihoods `scores` give to gesture `label` is
        that gesture at all: above the rejection threshold, and far enough above "none".
        """
        if scores[label] < self.reject_per_frame:
            return False
        margin = self.none_margin_per_frame
        return margin is None or "none" not in scores or scores[label] - scores["none"] >= margin

    def _score(self, symbols: np.ndarray) -> dict[str, float]:
        out = {}
        for g, m in self.hmms.items():
            out[g] = m.log_likelihood(symbols) / max(len(symbols), 1)
        return out

    def classify(self, features: np.ndarray) -> tuple[str, dict[str, float]]:
        """The gesture of a window of frames (or "none"), with per-frame log-likelihoods."""
        s = self._score(self.km.predict(features))
        best = max(s, key=s.get)
        if best == "none" or not self.is_gesture(best, s):
            return "none", s
        if best in ("G3", "G4") and self.join_screw is not None:
            best, _ = self.join_or_screw(features)
        return best, s

    # -- persistence (perception.models) ---------------------------------------------------------
    def _is_fitted(self) -> bool:
        return bool(self.hmms)

    def _classes(self) -> list[str]:
        return list(self.hmms)

    @classmethod
    def _requires(cls) -> dict[str, int]:
        return {"features": FEATURE_VERSION}

    def _to_arrays(self) -> dict[str, np.ndarray]:
        out = self.km.arrays("km")
        for g, m in self.hmms.items():
            out.update(m.arrays(f"hmm_{g}"))
        if self.rest_ends is not None:
            out["rest_ends"] = self.rest_ends
        if self.join_screw is not None:
            out.update(self.join_screw.model.arrays("join_screw"))
        return out

    def _fitted_json(self) -> dict:
        return {"reject_per_frame": self.reject_per_frame,
                "none_margin_per_frame": self.none_margin_per_frame, "mean_frames": self.mean_frames}

    @classmethod
    def _from_arrays(cls, arrays: dict[str, np.ndarray], header: dict) -> AssemblyClassifier:
        obj = cls(**header["params"])
        obj.meta = header["meta"]
        t = header["fitted"]
        obj.reject_per_frame, obj.none_margin_per_frame = t["reject_per_frame"], t["none_margin_per_frame"]
        obj.mean_frames = t["mean_frames"]
        obj.km = Nearest.read(arrays, "km")
        obj.hmms = {g: DiscreteHmm.read(arrays, f"hmm_{g}") for g in header["classes"]}
        obj.rest_ends = arrays.get("rest_ends")
        obj.join_screw = None
        if "join_screw.coef" in arrays:
            obj.join_screw = JoinScrew()
            obj.join_screw.model = Logistic.read(arrays, "join_screw")
        return obj


def confusion(clf: AssemblyClassifier, performances) -> dict:
    """Confusion matrix, accuracy, recall and precision per gesture (seed 3's Table 1)."""
    labels = list(GESTURES) + ["none"]
    M = np.zeros((len(GESTURES), len(labels)), int)
    for g, f in performances:
        if g not in GESTURES:
            continue
        pred, _ = clf.classify(f)
        M[GESTURES.index(g), labels.index(pred)] += 1
    recall = {g: round(float(M[i, i] / M[i].sum()), 4) for i, g in enumerate(GESTURES)}
    precision = {g: round(float(M[i, i] / max(M[:, i].sum(), 1)), 4) for i, g in enumerate(GESTURES)}
    return {"accuracy": round(float(np.trace(M[:, :len(GESTURES)]) / M.sum()), 4),
            "recall": recall, "precision": precision,
            "confusion": {"rows": list(GESTURES), "cols": labels, "counts": M.tolist()}}
