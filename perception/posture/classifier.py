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
- `hog_svm`: a histogram of oriented gradients of the whole crop (`posture_features.image_hog`)
  into an RBF SVM, trained on each crop and its mirror image (a left hand is a mirrored right
  one). No segmentation: on real colour photos of hands on cluttered backgrounds the
  silhouette the shape SVM reads is not there to find.

`perception.posture.selection` chooses among them by cross-validation grouped by person
on the user's own folder (`gesturearm train posture`, method `auto`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, ClassVar

import cv2
import numpy as np
from sklearn.cluster import MiniBatchKMeans
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from bridge.messages import POSTURES
from perception.errors import PerceptionError
from perception.models.base import StoredModel
from perception.models.numeric import Nearest, RbfSvm, Standardizer, scale_gamma
from perception.posture.features import (
    FEATURE_FORMAT,
    amplitude_features,
    amplitude_pixel_features,
    image_hog,
    pixel_features,
    shape_features,
    to_u8,
)

MODEL_FORMAT = 5  # 4: + amplitude SVM; 5: stored as arrays + JSON (perception.models)
HOG_FEATURES = 1764  # `image_hog`'s length
CLASSES = tuple(sorted(p for p in POSTURES if p != "unknown"))  # ("fist", "palm"): the SVM's 0 and 1
METHODS = ("sift_bow_svm", "shape_svm", "hog_svm")


class _Sift:
    def __init__(self):
        self._sift = cv2.SIFT_create()

    def descriptors(self, crop: np.ndarray) -> np.ndarray:
        g = to_u8(crop, 96)
        _, desc = self._sift.detectAndCompute(g, None)
        return desc if desc is not None else np.zeros((0, 128), np.float32)


@dataclass
class PostureClassifier(StoredModel):
    """Palm vs fist; `method` in METHODS. Train with `fit`, then `predict` one crop at a time.

    Fitted: `svm_` (and `scaler_` for shape_svm), `svm_amp_` / `scaler_amp_` when trained
    with amplitude crops, `vocabulary_` (the SIFT words) for sift_bow_svm.
    """

    KIND: ClassVar[str] = "posture"
    FORMAT: ClassVar[int] = MODEL_FORMAT

    method: str = "shape_svm"
    vocabulary_size: int = 50  # k-means words (sift_bow_svm)
    C: float = 1000.0  # the seed's SVM C (both methods use it)
    seed: int = 0
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        if self.method not in METHODS:
            raise PerceptionError(f"posture method must be one of {', '.join(METHODS)}, got {self.method!r}")
        self.svm_: RbfSvm | None = None
        self.scaler_: Standardizer | None = None
        self.svm_amp_: RbfSvm | None = None  # shape_svm with the amplitude features (fit with amplitudes)
        self.scaler_amp_: Standardizer | None = None
        self.vocabulary_: Nearest | None = None
        self._sklearn: dict[str, Any] = {}  # the fitted estimators, for comparison in tests; not saved
        self._sift = _Sift() if self.method == "sift_bow_svm" else None

    @property
    def uses_amplitude(self) -> bool:
        """Whether an amplitude crop given with the depth crop is used (see `fit`)."""
        return self.svm_amp_ is not None

    def _bow(self, desc: np.ndarray) -> np.ndarray:
        k = self.vocabulary_.n_clusters
        if len(desc) == 0:
            return np.zeros(k + 1)
        words = self.vocabulary_.predict(desc.astype(np.float32))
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
        if self.method == "hog_svm":
            return np.array([image_hog(c) for c in crops])
        return np.array([self._bow(self._sift.descriptors(c)) for c in crops])

    def _fit_svm(self, X: np.ndarray, y: np.ndarray, scaled: bool, name: str):
        """An RBF SVM (C, gamma as scikit-learn's "scale") on X, standardised first when
        `scaled`: (svm, scaler or None).
        """
        scaler = StandardScaler().fit(X) if scaled else None
        Z = scaler.transform(X) if scaled else X
        gamma = scale_gamma(Z)
        svc = SVC(C=self.C, kernel="rbf", gamma=gamma).fit(Z, y)
        self._sklearn[name] = (scaler, svc)
        return RbfSvm.of(svc, gamma), (Standardizer.of(scaler) if scaled else None)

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
        self.svm_amp_ = self.scaler_amp_ = None
        if self.method == "sift_bow_svm":
            descs = [self._sift.descriptors(c) for c in it]
            pool = np.vstack([d for d in descs if len(d)] or [np.zeros((1, 128), np.float32)])
            rng = np.random.default_rng(self.seed)
            if len(pool) > 50000:
                pool = pool[rng.choice(len(pool), 50000, replace=False)]
            k = min(self.vocabulary_size, max(2, len(pool)))
            self.vocabulary_ = Nearest.of(MiniBatchKMeans(k, random_state=self.seed, n_init=3).fit(pool))
            X = np.array([self._bow(d) for d in descs])
            self.svm_, self.scaler_ = self._fit_svm(X, y, False, "svm")
        elif self.method == "hog_svm":
            X = np.array([f for c in it for f in (image_hog(c), image_hog(np.ascontiguousarray(c[:, ::-1])))])
            self.svm_, self.scaler_ = self._fit_svm(X, np.repeat(y, 2), False, "svm")
        else:
            X = np.array([shape_features(c) for c in it])
            self.svm_, self.scaler_ = self._fit_svm(X, y, True, "svm")
            if amplitudes is not None:
                A = np.array([amplitude_features(c, a) for c, a in zip(crops, amplitudes)])
                self.svm_amp_, self.scaler_amp_ = self._fit_svm(np.hstack([X, A]), y, True, "svm_amp")
        self.meta.update(trained_on=len(labels), per_class={c: int((y == i).sum()) for i, c in
                                                            enumerate(CLASSES)},
                         with_amplitude=self.uses_amplitude, train_s=round(time.time() - t0, 2))
        return self

    def _margin(self, x: np.ndarray, amp: bool = False) -> np.ndarray:
        """SVM decision values of feature rows x (`amp`: of the amplitude SVM); > 0: palm."""
        svm, scaler = (self.svm_amp_, self.scaler_amp_) if amp else (self.svm_, self.scaler_)
        return svm.decision(scaler(x) if scaler is not None else x)

    def _trained(self) -> None:
        if self.svm_ is None:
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

    # -- persistence (perception.models) -------------------------------------------------------
    def _is_fitted(self) -> bool:
        return self.svm_ is not None

    def _classes(self) -> list[str]:
        return list(CLASSES)

    @classmethod
    def _requires(cls) -> dict[str, int]:
        return {"posture_features": FEATURE_FORMAT}

    def _to_arrays(self) -> dict[str, np.ndarray]:
        out = self.svm_.arrays("svm")
        for name, block in (("scaler", self.scaler_), ("svm_amp", self.svm_amp_),
                            ("scaler_amp", self.scaler_amp_), ("vocabulary", self.vocabulary_)):
            if block is not None:
                out.update(block.arrays(name))
        return out

    @classmethod
    def _from_arrays(cls, arrays: dict[str, np.ndarray], header: dict[str, Any]) -> PostureClassifier:
        if tuple(header.get("classes") or ()) != CLASSES:
            raise ValueError(f"classes {header.get('classes')}, this build's are {list(CLASSES)}")
        obj = cls(**header["params"], meta=header["meta"])
        has = {k.split(".")[0] for k in arrays}
        obj.svm_ = RbfSvm.read(arrays, "svm")
        obj.scaler_ = Standardizer.read(arrays, "scaler") if "scaler" in has else None
        obj.svm_amp_ = RbfSvm.read(arrays, "svm_amp") if "svm_amp" in has else None
        obj.scaler_amp_ = Standardizer.read(arrays, "scaler_amp") if "scaler_amp" in has else None
        obj.vocabulary_ = Nearest.read(arrays, "vocabulary") if "vocabulary" in has else None
        if obj.method == "hog_svm" and obj.svm_.support_vectors.shape[1] != HOG_FEATURES:
            raise ValueError(f"a hog_svm model reads {HOG_FEATURES} numbers, this one "
                             f"{obj.svm_.support_vectors.shape[1]}")
        if (obj.method == "shape_svm") != (obj.scaler_ is not None) or \
                (obj.method == "sift_bow_svm") != (obj.vocabulary_ is not None):
            need = "a scaler" if obj.method == "shape_svm" else "a vocabulary"
            raise ValueError(f"a {obj.method} model needs {need}")
        return obj
