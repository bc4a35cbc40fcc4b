"""Palm or fist from a hand crop: the ToF seed's SIFT bag of words + SVM, and ours.

Both take crops of any size, greyscale (amplitude) or depth, 8- or 16-bit or
float, with the background either 0 or left in (a threshold then finds the
hand), so a user can train them on their own camera's images.

- `sift_bow_svm` (the seed, as published): SIFT keypoints and descriptors on the
  greyscale crop (resized to 96 px), k-means vocabulary, normalised
  bag-of-words histogram, SVM with C = 1000 (RBF kernel).
- `shape_svm` (ours): the hand's silhouette, which is what tells an open
  spread hand from a fist: solidity (area / convex hull), convexity defect
  depths (the gaps between fingers), extent, elongation, Hu moments, a coarse
  8x8 occupancy grid, orientation histograms of the mask and a 4x4-cell
  HOG of the mask, and the relief of the crop's values over the hand (a plane
  and a quadric fitted to them: residuals, spread, curvature, slope, median),
  fed to a standardised RBF SVM (C = 1000, as the seed) evaluated in numpy.
  On a depth crop the relief is what tells a flat palm seen at a slant, whose
  fingers merge into a blob at 2 m, from a round fist. No keypoints are needed,
  so it also works on tiny crops where SIFT finds none, and it costs a fraction
  of SIFT's time. Trained with amplitude crops too (`fit(..., amplitudes=)`), a
  second SVM adds the amplitude's shading over the hand
  (`posture_features.amplitude_features`), used whenever an amplitude crop is
  given; without one the depth SVM answers.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from sklearn.cluster import MiniBatchKMeans
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from perception.errors import PerceptionError, read_model_file
from perception.posture_features import (
    amplitude_features,
    amplitude_pixel_features,
    pixel_features,
    shape_features,
    to_u8,
)

MODEL_FORMAT = 4  # 2: orientation histograms in float64; 3: + the crop's relief; 4: + amplitude SVM
CLASSES = ("fist", "palm")
METHODS = ("sift_bow_svm", "shape_svm")


class _Sift:
    def __init__(self):
        self._sift = cv2.SIFT_create()

    def descriptors(self, crop: np.ndarray) -> np.ndarray:
        g = to_u8(crop, 96)
        _, desc = self._sift.detectAndCompute(g, None)
        return desc if desc is not None else np.zeros((0, 128), np.float32)


@dataclass
class PostureClassifier:
    """Palm vs fist; `method` in METHODS. Train with `fit`, then `predict` one crop at a time."""

    method: str = "shape_svm"
    vocabulary_size: int = 50  # k-means words (sift_bow_svm)
    C: float = 1000.0  # the seed's SVM C (both methods use it)
    seed: int = 0
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        if self.method not in METHODS:
            raise PerceptionError(f"posture method must be one of {', '.join(METHODS)}, got {self.method!r}")
        self._model = None
        self._model_amp = None  # shape_svm with the amplitude features (fit with amplitudes)
        self._kmeans = None
        self._fast: dict[bool, tuple] = {}
        self._sift = _Sift() if self.method == "sift_bow_svm" else None

    @property
    def uses_amplitude(self) -> bool:
        """Whether an amplitude crop given with the depth crop is used (see `fit`)."""
        return self._model_amp is not None

    def _bow(self, desc: np.ndarray) -> np.ndarray:
        k = self._kmeans.n_clusters
        if len(desc) == 0:
            return np.zeros(k + 1)
        words = self._kmeans.predict(desc.astype(np.float32))
        h = np.bincount(words, minlength=k).astype(float)
        return np.append(h / h.sum(), np.log1p(len(desc)))

    def features(self, crops: list[np.ndarray], amplitudes: list[np.ndarray] | None = None
                 ) -> np.ndarray:
        """Feature matrix of crops (after `fit` for the SIFT vocabulary); shape_svm with
        `amplitudes` (one per crop): the amplitude features appended.
        """
        if self.method == "shape_svm":
            X = np.array([shape_features(c) for c in crops])
            if amplitudes is not None:
                X = np.hstack([X, np.array([amplitude_features(c, a)
                                            for c, a in zip(crops, amplitudes)])])
            return X
        return np.array([self._bow(self._sift.descriptors(c)) for c in crops])

    def fit(self, crops: list[np.ndarray], labels: list[str], progress=None,
            amplitudes: list[np.ndarray] | None = None) -> PostureClassifier:
        """Train on crops with labels in CLASSES. shape_svm with `amplitudes` (the amplitude
        crop of each depth crop) also trains the SVM that uses them.
        """
        bad = sorted(set(labels) - set(CLASSES))
        if bad:
            raise PerceptionError(f"posture labels must be {' or '.join(CLASSES)}, got {bad}")
        if len(set(labels)) < 2:
            raise PerceptionError("posture training needs examples of both palm and fist")
        if amplitudes is not None and (self.method != "shape_svm" or len(amplitudes) != len(crops)):
            raise PerceptionError(f"amplitude crops go with shape_svm, one per crop: "
                                  f"{len(amplitudes)} for {len(crops)} crops ({self.method})")
        t0 = time.time()
        y = np.array([CLASSES.index(lab) for lab in labels])
        it = progress(crops) if progress else crops
        if self.method == "sift_bow_svm":
            descs = [self._sift.descriptors(c) for c in it]
            pool = np.vstack([d for d in descs if len(d)] or [np.zeros((1, 128), np.float32)])
            rng = np.random.default_rng(self.seed)
            if len(pool) > 50000:
                pool = pool[rng.choice(len(pool), 50000, replace=False)]
            k = min(self.vocabulary_size, max(2, len(pool)))
            self._kmeans = MiniBatchKMeans(k, random_state=self.seed, n_init=3).fit(pool)
            X = np.array([self._bow(d) for d in descs])
            self._model = SVC(C=self.C, kernel="rbf", gamma="scale").fit(X, y)
        else:
            X = np.array([shape_features(c) for c in it])
            self._model = make_pipeline(StandardScaler(),
                                        SVC(C=self.C, kernel="rbf", gamma="scale")).fit(X, y)
            if amplitudes is not None:
                A = np.array([amplitude_features(c, a) for c, a in zip(crops, amplitudes)])
                self._model_amp = make_pipeline(StandardScaler(), SVC(
                    C=self.C, kernel="rbf", gamma="scale")).fit(np.hstack([X, A]), y)
        self._fast = {}
        self.meta.update(trained_on=len(labels), per_class={c: int((y == i).sum()) for i, c in
                                                            enumerate(CLASSES)},
                         with_amplitude=self.uses_amplitude, train_s=round(time.time() - t0, 2))
        return self

    def _svm_numbers(self, amp: bool) -> tuple:
        """shape_svm's scaler and RBF SVM as arrays (evaluated without sklearn, which costs
        ~0.3 ms a call): mean, scale, support vectors, their |sv|^2, dual coefficients,
        intercept, gamma.
        """
        if amp not in self._fast:
            model = self._model_amp if amp else self._model
            scaler, svc = model[0], model[-1]
            sv = np.ascontiguousarray(svc.support_vectors_)
            self._fast[amp] = (scaler.mean_, scaler.scale_, sv, np.einsum("ij,ij->i", sv, sv),
                               np.ascontiguousarray(svc.dual_coef_[0]), float(svc.intercept_[0]),
                               float(svc._gamma))
        return self._fast[amp]

    def _margin(self, x: np.ndarray, amp: bool = False) -> np.ndarray:
        """SVM decision values of feature rows x (`amp`: of the amplitude SVM)."""
        if self.method != "shape_svm":
            return self._model.decision_function(x)
        mean, scale, sv, sv2, coef, b, gamma = self._svm_numbers(amp)
        z = (x - mean) / scale
        d2 = sv2[None, :] - 2 * z @ sv.T + np.einsum("ij,ij->i", z, z)[:, None]
        return np.exp(-gamma * np.maximum(d2, 0)) @ coef + b

    def _trained(self) -> None:
        if self._model is None:
            raise PerceptionError("the posture classifier is not trained; fit or load a model")

    def predict(self, crop: np.ndarray, amplitude: np.ndarray | None = None) -> tuple[str, float]:
        """(label, confidence in [0.5, 1]) for one crop; with its amplitude crop when the
        model uses one (`uses_amplitude`; otherwise it is ignored).
        """
        self._trained()
        amp = amplitude is not None and self.uses_amplitude
        return self._label(self._margin(self.features([crop], [amplitude] if amp else None), amp))

    def predict_pixels(self, image: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                       amplitude: np.ndarray | None = None) -> tuple[str, float]:
        """`predict` for shape_svm from the hand's pixels of a whole depth image (and of its
        amplitude image): the tracker knows them, so the mask is not found again by
        thresholding a crop. Gives what `predict(hand_crop(image, rows, cols), ...)` gives.
        """
        xa = (amplitude_pixel_features(amplitude, rows, cols)
              if amplitude is not None and self.uses_amplitude else None)
        return self.predict_features(pixel_features(image, rows, cols), xa)

    def predict_features(self, x: np.ndarray, x_amplitude: np.ndarray | None = None
                         ) -> tuple[str, float]:
        """`predict` for shape_svm from a crop's `shape_features` (or `pixel_features`) and,
        for a model that uses them, its `amplitude_features`.
        """
        if self.method != "shape_svm":
            raise PerceptionError(f"predicting from shape features needs a shape_svm model, "
                                  f"this one is {self.method}")
        self._trained()
        amp = x_amplitude is not None and self.uses_amplitude
        row = np.concatenate([x, x_amplitude]) if amp else np.asarray(x, dtype=float)
        return self._label(self._margin(row[None, :], amp))

    def _label(self, margins: np.ndarray) -> tuple[str, float]:
        margin = float(margins[0])
        return CLASSES[int(margin > 0)], float(1.0 / (1.0 + np.exp(-2.0 * abs(margin))))

    def predict_many(self, crops: list[np.ndarray], amplitudes: list[np.ndarray] | None = None
                     ) -> list[str]:
        """Labels of several crops (with their amplitude crops, see `predict`)."""
        if not crops:
            return []
        self._trained()
        amp = amplitudes is not None and self.uses_amplitude
        m = self._margin(self.features(crops, amplitudes if amp else None), amp)
        return [CLASSES[int(v > 0)] for v in m]

    # -- persistence -------------------------------------------------------------------------
    def save(self, path: Path) -> None:
        """Write the model with its metadata (format, method, classes)."""
        import joblib

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        joblib.dump({"format": MODEL_FORMAT, "kind": "posture", "method": self.method,
                     "classes": CLASSES, "vocabulary_size": self.vocabulary_size, "C": self.C,
                     "meta": self.meta, "model": self._model, "model_amplitude": self._model_amp,
                     "kmeans": self._kmeans}, path)

    @classmethod
    def load(cls, path: Path) -> PostureClassifier:
        """Read a model written by `save`; refuses other kinds or formats with a clear error."""
        d = read_model_file(path, "posture")
        if d.get("format") != MODEL_FORMAT or tuple(d.get("classes", ())) != CLASSES:
            raise PerceptionError(f"{path} has model format {d.get('format')} / classes "
                                  f"{d.get('classes')}; this build reads format {MODEL_FORMAT}")
        obj = cls(d["method"], d["vocabulary_size"], d["C"], meta=d["meta"])
        obj._model, obj._model_amp, obj._kmeans = d["model"], d.get("model_amplitude"), d["kmeans"]
        return obj
