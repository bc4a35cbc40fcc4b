"""Fitted numbers and their inference, in numpy: what a stored model holds.

Each block is taken from a fitted scikit-learn (or hmmlearn) estimator through its
public attributes only (`of(...)`), evaluated without it, and written to / read from
a model file's arrays under a prefix (`arrays(prefix)`, `read(arrays, prefix)`). So a
model trained here with one library version loads and gives the same numbers with
another, and inference needs no pickle.

- `Standardizer`: StandardScaler (mean, scale).
- `RbfSvm`: an RBF-kernel SVC, binary (decision value) or one-vs-one multi-class
  (libsvm's vote). Its `gamma` is given explicitly at fit time, never read back.
- `Nearest`: k-means' nearest centre.
- `Mlp`: a ReLU MLP with a softmax output (MLPClassifier).
- `Logistic`: logistic regression, binary or multinomial.
- `DiscreteHmm`: a discrete (categorical) HMM's log-likelihood, by the scaled forward pass.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


def _pre(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


class Block:
    """Arrays under a prefix; a subclass is a dataclass whose fields are all arrays."""

    def arrays(self, prefix: str = "") -> dict[str, np.ndarray]:
        """The block's fields as `{prefix.field: array}`."""
        return {_pre(prefix, f.name): np.asarray(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def read(cls, arrays: dict[str, np.ndarray], prefix: str = ""):
        """The block stored under `prefix` of `arrays` (KeyError naming the array if absent)."""
        return cls(**{f.name: arrays[_pre(prefix, f.name)] for f in fields(cls)})


def scale_gamma(X: np.ndarray) -> float:
    """The RBF width scikit-learn's `gamma="scale"` picks for training data X:
    1 / (n_features * var(X)); 1 where X does not vary.
    """
    var = float(np.asarray(X, dtype=float).var())
    return 1.0 / (X.shape[1] * var) if var > 0 else 1.0


@dataclass
class Standardizer(Block):
    """(x - mean) / scale."""

    mean: np.ndarray
    scale: np.ndarray

    @classmethod
    def of(cls, scaler) -> Standardizer:
        """From a fitted StandardScaler."""
        return cls(np.asarray(scaler.mean_, float), np.asarray(scaler.scale_, float))

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """The standardised rows of X."""
        return (X - self.mean) / self.scale


@dataclass
class RbfSvm(Block):
    """An RBF SVC's support vectors, dual coefficients, intercepts and class sizes."""

    support_vectors: np.ndarray  # (n_sv, n_features), grouped by class
    dual_coef: np.ndarray  # (n_classes - 1, n_sv)
    intercept: np.ndarray  # (n_classes * (n_classes - 1) / 2,)
    n_support: np.ndarray  # (n_classes,) support vectors per class
    gamma: np.ndarray  # () the kernel's width

    def __post_init__(self):
        self.support_vectors = np.ascontiguousarray(self.support_vectors, dtype=float)
        self.dual_coef = np.ascontiguousarray(self.dual_coef, dtype=float)
        self.intercept = np.asarray(self.intercept, dtype=float)
        self.n_support = np.asarray(self.n_support, dtype=np.int64)
        self.gamma = np.asarray(float(self.gamma))
        sv = self.support_vectors
        self._sv2 = np.einsum("ij,ij->i", sv, sv)
        self._g = float(self.gamma)
        self._coef0 = np.ascontiguousarray(self.dual_coef[0])
        self._b0 = float(self.intercept[0])

    @classmethod
    def of(cls, svc, gamma: float) -> RbfSvm:
        """From a fitted `SVC(kernel="rbf", gamma=gamma)`."""
        if svc.kernel != "rbf":
            raise ValueError(f"an RBF SVC is stored, not a {svc.kernel!r} one")
        return cls(svc.support_vectors_, svc.dual_coef_, svc.intercept_, svc.n_support_, gamma)

    def kernel(self, X: np.ndarray) -> np.ndarray:
        """exp(-gamma |x - sv|^2) of every row of X and every support vector."""
        d2 = self._sv2[None, :] - 2 * X @ self.support_vectors.T + np.einsum("ij,ij->i", X, X)[:, None]
        return np.exp(-self._g * np.maximum(d2, 0))

    def decision(self, X: np.ndarray) -> np.ndarray:
        """Binary: the decision value of each row (> 0: the second class)."""
        return self.kernel(X) @ self._coef0 + self._b0

    def predict_index(self, X: np.ndarray) -> np.ndarray:
        """The class index of each row: binary by the sign, else libsvm's one-vs-one vote
        (a tie goes to the lower index, as libsvm's).
        """
        n = len(self.n_support)
        if n == 2:
            return (self.decision(X) > 0).astype(int)
        K = self.kernel(X)
        start = np.r_[0, np.cumsum(self.n_support)]
        votes = np.zeros((len(X), n), dtype=int)
        p = 0
        for i in range(n):
            si = slice(start[i], start[i + 1])
            for j in range(i + 1, n):
                sj = slice(start[j], start[j + 1])
                d = (K[:, si] @ self.dual_coef[j - 1, si] + K[:, sj] @ self.dual_coef[i, sj]
                     + self.intercept[p])
                votes[np.arange(len(X)), np.where(d > 0, i, j)] += 1
                p += 1
        return np.argmax(votes, axis=1)


@dataclass
class Nearest(Block):
    """k-means: the index of the nearest centre."""

    centres: np.ndarray

    @classmethod
    def of(cls, kmeans) -> Nearest:
        """From fitted KMeans / MiniBatchKMeans."""
        return cls(np.asarray(kmeans.cluster_centers_, float))

    @property
    def n_clusters(self) -> int:
        """How many centres."""
        return len(self.centres)

    def predict(self, X: np.ndarray) -> np.ndarray:
        """The nearest centre of each row of X (squared Euclidean distance)."""
        X = np.asarray(X, dtype=float)
        c = self.centres
        d2 = np.einsum("ij,ij->i", c, c)[None, :] - 2 * X @ c.T
        return np.argmin(d2, axis=1)


@dataclass
class Mlp(Block):
    """A ReLU MLP with a softmax output; `weights` and `biases` flattened with `shapes`."""

    weights: np.ndarray  # every layer's weight matrix, raveled one after the other
    biases: np.ndarray
    shapes: np.ndarray  # (layers, 2) the weight matrices' shapes
    classes: np.ndarray  # the class index of each output

    def __post_init__(self):
        self.shapes = np.asarray(self.shapes, dtype=np.int64).reshape(-1, 2)
        self.classes = np.asarray(self.classes, dtype=np.int64)
        self._W, self._b = [], []
        w = b = 0
        for r, c in self.shapes:
            self._W.append(np.asarray(self.weights[w:w + r * c], float).reshape(r, c))
            self._b.append(np.asarray(self.biases[b:b + c], float))
            w, b = w + r * c, b + c

    @classmethod
    def of(cls, mlp) -> Mlp:
        """From a fitted MLPClassifier (ReLU hidden layers, more than two classes)."""
        if mlp.activation != "relu" or mlp.out_activation_ != "softmax":
            raise ValueError(f"a ReLU/softmax MLP is stored, not {mlp.activation}/{mlp.out_activation_}")
        return cls(np.concatenate([W.ravel() for W in mlp.coefs_]),
                   np.concatenate(mlp.intercepts_), [W.shape for W in mlp.coefs_], mlp.classes_)

    def proba(self, x: np.ndarray) -> np.ndarray:
        """Softmax posteriors of the rows of x (over `classes`)."""
        h = x
        for W, b in zip(self._W[:-1], self._b[:-1]):
            h = np.maximum(h @ W + b, 0)
        z = h @ self._W[-1] + self._b[-1]
        z = z - z.max(axis=-1, keepdims=True)
        e = np.exp(z)
        return e / e.sum(axis=-1, keepdims=True)


@dataclass
class Logistic(Block):
    """Logistic regression: one row of coefficients (binary) or one per class."""

    coef: np.ndarray
    intercept: np.ndarray
    classes: np.ndarray

    @classmethod
    def of(cls, lr) -> Logistic:
        """From a fitted LogisticRegression."""
        return cls(np.asarray(lr.coef_, float), np.asarray(lr.intercept_, float), np.asarray(lr.classes_))

    def proba(self, X: np.ndarray) -> np.ndarray:
        """(n, n_classes) class probabilities of the rows of X."""
        z = np.asarray(X, dtype=float) @ self.coef.T + self.intercept
        if self.coef.shape[0] == 1:
            p = 1.0 / (1.0 + np.exp(-z[:, 0]))
            return np.stack([1 - p, p], axis=1)
        z = z - z.max(axis=1, keepdims=True)
        e = np.exp(z)
        return e / e.sum(axis=1, keepdims=True)


@dataclass
class DiscreteHmm(Block):
    """A discrete HMM: start, transition and emission probabilities."""

    startprob: np.ndarray  # (states,)
    transmat: np.ndarray  # (states, states)
    emissionprob: np.ndarray  # (states, symbols)

    @classmethod
    def of(cls, hmm) -> DiscreteHmm:
        """From a fitted hmmlearn CategoricalHMM."""
        return cls(np.asarray(hmm.startprob_, float), np.asarray(hmm.transmat_, float),
                   np.asarray(hmm.emissionprob_, float))

    def log_likelihood(self, symbols: np.ndarray) -> float:
        """Log P(symbols) by the forward pass, rescaled at every step (-inf: impossible)."""
        s = np.asarray(symbols, dtype=np.int64).ravel()
        if len(s) == 0:
            return 0.0
        if s.min() < 0 or s.max() >= self.emissionprob.shape[1]:
            raise ValueError(f"symbols must lie in [0, {self.emissionprob.shape[1]})")
        B = self.emissionprob[:, s]  # (states, n)
        alpha = self.startprob * B[:, 0]
        total = 0.0
        A = self.transmat
        for t in range(len(s)):
            if t:
                alpha = (alpha @ A) * B[:, t]
            c = float(alpha.sum())
            if c <= 0.0:
                return -np.inf
            total += np.log(c)
            alpha = alpha / c
        return total
