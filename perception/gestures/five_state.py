"""The five-state arm-gesture classifier of the arm-gesture seed: MLP with RBF feedback.

Input per frame: the last 10 frames of the 4 arm angles (40 numbers), plus 4
numbers fed back from an RBF network that predicts the next state from the
MLP's previous output (44 in all, as in the paper). Training, as the seed:
the RBF network is trained on a subset of operators disjoint from the MLP's,
to predict the state at t+1 from a feedback-free MLP's posterior at t; then
the final MLP learns with the fed-back numbers. The fed-back numbers it learns
from come from posteriors of feedback-free MLPs that did not see the sequence
(cross-fitted over `feedback_folds` blocks of operators): fed from the MLP's own
training posteriors, nearly always right, it learned to trust the feedback more
than a test sequence's deserves, and the loop fed its own errors back (on depth
angles idle fell from 0.94 to 0.82 TP). The ablation (`feedback=False`) is the
same MLP on the 40 numbers only.

`lag` (frames, default 0 = the seed's causal classifier): trained to say the
state of the frame `lag` frames back, so the 10-frame window holds `lag` frames
after it; the start and the end of a move are seen, at the cost of `lag` / 30 s.

`OURS`, our variant through depth: no feedback, a 30-frame history read every
second frame (15 poses, 60 inputs), 8 frames of look-ahead (267 ms), the
training sequences also played at 0.7-1.4 times their speed, and the averaged
posteriors of 5 MLPs trained from different seeds. A min-jerk phase begins and
ends at rest, so its first and last frames look like the state beside it; the
longer window sees the whole speed profile of a move and the look-ahead its
start (`gesturearm eval gestures`).

Online: `update(angles) -> (state, scores)`, one arm, one frame at a time;
the forward passes run in numpy (~20 us) instead of sklearn's predict_proba
(~150 us per call). `ClassLabelFilter` is the optional debouncing post-filter
(majority over a window with a null label, like GRT's class-label filter).
"""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import asdict, dataclass
from typing import ClassVar

import numpy as np
from sklearn.cluster import KMeans
from sklearn.linear_model import LogisticRegression
from sklearn.neural_network import MLPClassifier
from sklearn.preprocessing import StandardScaler

from bridge.messages import GESTURE_STATES as STATES
from perception.models.base import StoredModel
from perception.models.numeric import Logistic, Mlp, Standardizer

HISTORY = 10
N_FEEDBACK = 4  # the predicted probabilities of the 4 non-idle states


def lagged(labels: np.ndarray, lag: int) -> np.ndarray:
    """The labels a classifier with look-ahead `lag` is scored (and trained) against: at
    frame t the state of frame t - lag (the first state repeated before the start).
    """
    labels = np.asarray(labels)
    if lag <= 0 or len(labels) == 0:
        return labels
    return np.r_[np.full(min(lag, len(labels)), labels[0]), labels[:-lag]][:len(labels)]


def windows(angles: np.ndarray, history: int = HISTORY, step: int = 1) -> np.ndarray:
    """(n, 4 * ceil(history / step)): for each frame the last `history` frames of angles
    (the first repeated), every `step`-th one ending with the newest: 40 numbers for the
    seed's 10 frames.
    """
    n = len(angles)
    pad = np.vstack([np.repeat(angles[:1], history - 1, 0), angles])
    idx = np.arange(n)[:, None] + _taps(history, step)[None, :]
    w = pad[idx]  # (n, taps, 4)
    # the newest pose and the motion over the window (relative to the newest pose)
    return np.concatenate([w[:, -1, :], (w[:, :-1, :] - w[:, -1:, :]).reshape(n, -1)], axis=1)


def time_warped(angles: np.ndarray, labels: np.ndarray, factor: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """The sequence played `factor` times as fast (angles interpolated linearly, each new
    frame labelled as the nearest old one): an operator quicker or slower than those seen.
    """
    n = len(angles)
    t = np.minimum(np.arange(int(round((n - 1) / factor)) + 1) * factor, n - 1)
    q = np.stack([np.interp(t, np.arange(n), angles[:, k]) for k in range(angles.shape[1])], 1)
    return q, np.asarray(labels)[np.round(t).astype(int)]


def _taps(history: int, step: int) -> np.ndarray:
    """The frames of a `history`-frame window that are read: every `step`-th, the newest last."""
    return np.arange((history - 1) % step, history, step)


class _Rbf:
    """RBF network: k-means centres, Gaussian activations, logistic output layer."""

    def __init__(self, k: int = 20, seed: int = 0):
        self.k, self.seed = k, seed

    def fit(self, X: np.ndarray, y: np.ndarray) -> _Rbf:
        self.centres = KMeans(self.k, n_init=4, random_state=self.seed).fit(X).cluster_centers_
        c = self.centres
        d = np.linalg.norm(c[:, None] - c[None], axis=2)
        self.width = float(np.median(d[d > 0])) if np.any(d > 0) else 1.0
        self.out = Logistic.of(LogisticRegression(max_iter=2000).fit(self._phi(X), y))
        # make sure all 5 classes have a column (-1: a state the training never had)
        classes = list(self.out.classes)
        self.cols = np.array([classes.index(i) if i in classes else -1 for i in range(len(STATES))])
        return self

    def _phi(self, X: np.ndarray) -> np.ndarray:
        d2 = ((X[:, None, :] - self.centres[None]) ** 2).sum(-1)
        return np.exp(-d2 / (2 * self.width ** 2))

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        p = self.out.proba(self._phi(X))
        full = np.zeros((len(X), len(STATES)))
        for i, c in enumerate(self.cols):
            if c >= 0:
                full[:, i] = p[:, c]
        return full

    def arrays(self, prefix: str) -> dict[str, np.ndarray]:
        """What is stored of it."""
        return {f"{prefix}.centres": self.centres, f"{prefix}.width": np.asarray(self.width),
                f"{prefix}.cols": self.cols, **self.out.arrays(f"{prefix}.out")}

    @classmethod
    def read(cls, arrays: dict[str, np.ndarray], prefix: str) -> _Rbf:
        """The network stored under `prefix`."""
        rbf = cls(len(arrays[f"{prefix}.centres"]))
        rbf.centres, rbf.width = arrays[f"{prefix}.centres"], float(arrays[f"{prefix}.width"])
        rbf.cols, rbf.out = arrays[f"{prefix}.cols"].astype(int), Logistic.read(arrays, f"{prefix}.out")
        return rbf


def _forward(mlps: list[Mlp], x: np.ndarray) -> np.ndarray:
    """Posteriors of the rows of x: one MLP's, or the mean of an ensemble's."""
    if len(mlps) == 1:
        return mlps[0].proba(x)
    return sum(m.proba(x) for m in mlps) / len(mlps)


@dataclass
class FiveStateConfig:
    """Settings of the five-state MLP and its RBF feedback."""
    hidden: tuple[int, int] = (64, 32)
    rbf_centres: int = 20
    feedback: bool = True
    feedback_folds: int = 4  # cross-fitting of the final MLP's training feedback
    lag: int = 0  # frames of look-ahead: the state said at frame t is frame t - lag's
    history: int = HISTORY  # frames of angles the MLP sees
    step: int = 1  # every step-th of them (the newest always)
    ensemble: int = 1  # MLPs (seeds seed, seed + 1, ...) whose posteriors are averaged
    speeds: tuple[float, ...] = ()  # the MLP also learns its sequences time-warped by these
    jobs: int = 1  # processes fitting the ensemble
    # decide by posterior / the class's share of the training frames (the balanced rule:
    # every class's frames weigh alike, so the short transitions are not outvoted by idle)
    balanced: bool = False
    seed: int = 0


OURS = FiveStateConfig(hidden=(128, 64), feedback=False, lag=8, history=30, step=2, ensemble=5,
                       speeds=(0.7, 0.85, 1.2, 1.4), jobs=2, balanced=True)


class FiveStateClassifier(StoredModel):
    """Per-arm online classifier of idle / preparation / pointing / hello / retraction.

    Fitted: `scaler` (the windows' standardisation), `mlp` (one MLP or an ensemble),
    `rbf` (the feedback network, or None), `prior` (each state's share of the training
    frames).
    """

    KIND: ClassVar[str] = "five-state"
    FORMAT: ClassVar[int] = 1

    def __init__(self, config: FiveStateConfig | None = None):
        self.config = config or FiveStateConfig()
        self.meta: dict = {}
        self.mlp: list[Mlp] | None = None
        self.reset()

    # -- training -----------------------------------------------------------------------------
    def _mlp(self, offset: int = 0) -> MLPClassifier:
        c = self.config
        return MLPClassifier(c.hidden, max_iter=400, early_stopping=True, random_state=c.seed + offset)

    def _final(self, X: np.ndarray, y: np.ndarray, first: Mlp | None = None) -> list[Mlp]:
        """The final MLP, or `config.ensemble` of them (`first`, already fitted, is seed 0),
        fitted on `config.jobs` processes.
        """
        from joblib import Parallel, delayed

        todo = [k for k in range(self.config.ensemble) if not (k == 0 and first is not None)]
        fitted = Parallel(n_jobs=min(self.config.jobs, len(todo)) if todo else 1)(
            delayed(self._mlp(k).fit)(X, y) for k in todo)
        self._sklearn["mlps"] = ([self._sklearn["mlp0"]] if first is not None else []) + list(fitted)
        return ([first] if first is not None else []) + [Mlp.of(m) for m in fitted]

    def fit(self, seqs_mlp: list[tuple[np.ndarray, np.ndarray]],
            seqs_rbf: list[tuple[np.ndarray, np.ndarray]] | None = None) -> FiveStateClassifier:
        """Train on (angles, labels) sequences; `seqs_rbf` (other operators) for the RBF net.
        Labels are each frame's own state; `config.lag` shifts them here.
        """
        lag = self.config.lag
        # each sequence's warped copies beside it (the feedback's folds keep them together)
        seqs_mlp = [s for q, lab in seqs_mlp
                    for s in [(q, lab)] + [time_warped(q, lab, f) for f in self.config.speeds]]
        seqs_mlp = [(q, lagged(lab, lag)) for q, lab in seqs_mlp]
        Xs = [self._windows(q) for q, _ in seqs_mlp]
        ya = np.concatenate([lab for _, lab in seqs_mlp])
        # each state's share of the training frames (a state never seen: a share of one
        # frame, so that the balanced rule stays finite)
        self.prior = np.maximum(np.bincount(ya, minlength=len(STATES)), 1) / len(ya)
        # the fitted estimators, kept for comparison in tests (not stored)
        self._sklearn = {"scaler": StandardScaler().fit(np.vstack(Xs))}
        self.scaler = Standardizer.of(self._sklearn["scaler"])
        Xs = [self.scaler(x) for x in Xs]
        X = np.vstack(Xs)
        self._sklearn["mlp0"] = self._mlp().fit(X, ya)
        mlp0 = Mlp.of(self._sklearn["mlp0"])
        self.mlp0 = mlp0  # the feedback-free MLP (training only; not stored)
        if not self.config.feedback:
            self.mlp = self._final(X, ya, mlp0)
            self.rbf = None
            return self
        if not seqs_rbf:
            raise ValueError("the RBF network needs its own (disjoint) training sequences")
        # RBF: MLP0 posterior at t -> state at t+1, on the disjoint subset
        P, Y = [], []
        for q, lab in seqs_rbf:
            p = self._proba([mlp0], self.scaler(self._windows(q)))
            P.append(p[:-1])
            Y.append(lagged(lab, lag)[1:])
        self.rbf = _Rbf(self.config.rbf_centres, self.config.seed).fit(np.vstack(P), np.concatenate(Y))
        # the final MLP with the fed-back numbers (from a previous posterior of an MLP that
        # did not learn from the sequence)
        X1 = []
        for x, p0 in zip(Xs, self._held_out_posteriors(Xs, [lab for _, lab in seqs_mlp])):
            fb = self.rbf.predict_proba(np.vstack([p0[:1], p0[:-1]]))[:, 1:]
            X1.append(np.hstack([x, fb]))
        self.mlp = self._final(np.vstack(X1), ya)
        return self

    def _windows(self, angles: np.ndarray) -> np.ndarray:
        return windows(angles, self.config.history, self.config.step)

    def _held_out_posteriors(self, Xs: list[np.ndarray], ys: list[np.ndarray]) -> list[np.ndarray]:
        """Feedback-free MLP posteriors of each training sequence from an MLP trained on the
        other blocks of sequences (contiguous blocks: one operator's sequences stay together
        when they are listed together); in-sample (`mlp0`) when there are too few sequences.
        """
        k = min(self.config.feedback_folds, len(Xs))
        if k < 2:
            return [self._proba([self.mlp0], x) for x in Xs]
        fold = np.arange(len(Xs)) * k // len(Xs)
        out: list[np.ndarray] = [np.empty(0)] * len(Xs)
        for f in range(k):
            rest = np.flatnonzero(fold != f)
            m = [Mlp.of(self._mlp().fit(np.vstack([Xs[i] for i in rest]),
                                        np.concatenate([ys[i] for i in rest])))]
            for i in np.flatnonzero(fold == f):
                out[i] = self._proba(m, Xs[i])
        return out

    @staticmethod
    def _proba(mlps: list[Mlp], X: np.ndarray) -> np.ndarray:
        p = _forward(mlps, X)
        full = np.zeros((len(X), len(STATES)))
        full[:, mlps[0].classes] = p
        return full

    # -- persistence (perception.models) ---------------------------------------------------------
    def get_params(self) -> dict:
        """The configuration (all its hyper-parameters)."""
        return asdict(self.config)

    def _is_fitted(self) -> bool:
        return self.mlp is not None

    def _classes(self) -> list[str]:
        return list(STATES)

    def _to_arrays(self) -> dict[str, np.ndarray]:
        out = {"prior": self.prior, **self.scaler.arrays("scaler")}
        for i, m in enumerate(self.mlp):
            out.update(m.arrays(f"mlp{i}"))
        if self.rbf is not None:
            out.update(self.rbf.arrays("rbf"))
        return out

    @classmethod
    def _from_arrays(cls, arrays: dict[str, np.ndarray], header: dict) -> FiveStateClassifier:
        if list(header.get("classes") or ()) != list(STATES):
            raise ValueError(f"states {header.get('classes')}, this build's are {list(STATES)}")
        params = {k: tuple(v) if isinstance(v, list) else v for k, v in header["params"].items()}
        obj = cls(FiveStateConfig(**params))
        obj.meta = header["meta"]
        obj.prior, obj.scaler = arrays["prior"], Standardizer.read(arrays, "scaler")
        obj.mlp = [Mlp.read(arrays, f"mlp{i}") for i in range(obj.config.ensemble)]
        obj.rbf = _Rbf.read(arrays, "rbf") if obj.config.feedback else None
        return obj

    # -- online ----------------------------------------------------------------------------------

    def reset(self) -> None:
        """Forget the history (a new sequence or a lost arm)."""
        self._hist: deque[np.ndarray] = deque(maxlen=self.config.history)
        self._read = _taps(self.config.history, self.config.step)
        self._prev: np.ndarray | None = None

    def update(self, angles: np.ndarray) -> tuple[str, dict[str, float]]:
        """One frame of one arm's 4 angles [rad] -> (state, score per state): the state of
        this frame, or with `config.lag` of the frame that many frames back. The scores are
        the MLP's posteriors; with `config.balanced`, divided by the training shares and
        summing to one again.
        """
        a = np.asarray(angles, dtype=float)
        if not self._hist:
            for _ in range(self.config.history - 1):
                self._hist.append(a)
        self._hist.append(a)
        w = np.array(self._hist)[self._read]
        x = np.concatenate([w[-1], (w[:-1] - w[-1]).ravel()])[None]
        x = self.scaler(x)
        if self.rbf is not None:
            prev = self._prev if self._prev is not None else np.eye(len(STATES))[0][None]
            fb = self.rbf.predict_proba(prev)[:, 1:]
            x = np.hstack([x, fb])
        p = self._proba(self.mlp, x)
        self._prev = p
        if self.config.balanced:
            p = p / self.prior
            p /= p.sum()
        i = int(np.argmax(p[0]))
        return STATES[i], {s: float(v) for s, v in zip(STATES, p[0])}

    def predict_sequence(self, angles: np.ndarray) -> np.ndarray:
        """State indices of a whole sequence, run online frame by frame (with feedback)."""
        self.reset()
        return np.array([STATES.index(self.update(a)[0]) for a in angles])


class ClassLabelFilter:
    """Debouncing: the label that holds a majority of the last `window` frames, else None."""

    def __init__(self, window: int = 5, min_count: int = 3):
        self.window, self.min_count = window, min_count
        self._buf: deque[str] = deque(maxlen=window)

    def __call__(self, label: str) -> str | None:
        """Add one frame's label; the debounced label, or None."""
        self._buf.append(label)
        lab, n = Counter(self._buf).most_common(1)[0]
        return lab if n >= self.min_count else None
