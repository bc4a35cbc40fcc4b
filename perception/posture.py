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
  HOG of the mask, fed to a standardised RBF SVM (C = 1000, as the seed)
  evaluated in numpy. No keypoints are needed, so it also works on tiny crops
  where SIFT finds none, and it costs a fraction of SIFT's time.
"""

from __future__ import annotations

import math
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

from perception.errors import PerceptionError
from perception.posture_kernels import orientation_histograms

MODEL_FORMAT = 2  # 2: orientation histograms in float64 (bins at exact edges may differ)
CLASSES = ("fist", "palm")
METHODS = ("sift_bow_svm", "shape_svm")


def _to_float(crop: np.ndarray) -> np.ndarray:
    a = np.asarray(crop)
    if a.ndim == 3:
        a = cv2.cvtColor(a.astype(np.float32), cv2.COLOR_BGR2GRAY)
    if a.ndim != 2 or a.size == 0:
        raise PerceptionError(f"a crop must be a non-empty 2-D image, got shape {a.shape}")
    return np.nan_to_num(a.astype(np.float32), nan=0.0, posinf=0.0, neginf=0.0)


def hand_mask(crop: np.ndarray) -> np.ndarray:
    """The hand's pixels: non-zero when the background was zeroed, else Otsu's threshold."""
    a = _to_float(crop)
    nz = a > 0
    if nz.mean() < 0.97:  # the background is already 0
        return nz
    g = cv2.normalize(a, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    _, m = cv2.threshold(g, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return m > 0


def to_u8(crop: np.ndarray, size: int | None = None) -> np.ndarray:
    """Greyscale crop as 8-bit (min-max over the hand), optionally resized so the long side is `size`."""
    a = _to_float(crop)
    m = a > 0
    if np.any(m):
        lo, hi = float(a[m].min()), float(a[m].max())
        a = np.where(m, (a - lo) / max(hi - lo, 1e-9) * 205 + 50, 0)
    g = np.clip(a, 0, 255).astype(np.uint8)
    if size:
        s = size / max(g.shape)
        g = cv2.resize(g, (max(1, round(g.shape[1] * s)), max(1, round(g.shape[0] * s))),
                       interpolation=cv2.INTER_LINEAR)
    return g


# -- features -----------------------------------------------------------------------------
def _square(a: np.ndarray, n: int) -> np.ndarray:
    h, w = a.shape
    side = max(h, w)
    out = np.zeros((side, side), np.float32)
    out[(side - h) // 2:(side - h) // 2 + h, (side - w) // 2:(side - w) // 2 + w] = a
    return cv2.resize(out, (n, n), interpolation=cv2.INTER_AREA)


def mask_hog(mask: np.ndarray, n: int = 32, cell: int = 8, bins: int = 9) -> np.ndarray:
    """Gradient-orientation histograms (HOG-like, 4x4 cells) of a hand mask, L2-normalised."""
    h = orientation_histograms(_square(mask.astype(np.float32), n), cell, bins)
    return h / (np.linalg.norm(h) + 1e-9)


def shape_features(crop: np.ndarray) -> np.ndarray:
    """The `shape_svm` feature vector of one crop (fixed length): silhouette + mask HOG."""
    return _mask_features(hand_mask(crop))


def _mask_features(mask: np.ndarray) -> np.ndarray:
    return np.concatenate([_silhouette(mask), mask_hog(mask)])


def _silhouette(hand: np.ndarray) -> np.ndarray:
    """Scale-free silhouette numbers of a hand mask: solidity, defects, extent, elongation,
    Hu, occupancy.
    """
    mask = hand.astype(np.uint8)
    n_feat = 12 + 64 + 16  # head numbers, 8x8 occupancy, 16 orientation bins
    if mask.sum() < 5:
        return np.zeros(n_feat)
    s = 64 / max(mask.shape)
    m = cv2.resize(mask, (max(2, round(mask.shape[1] * s)), max(2, round(mask.shape[0] * s))),
                   interpolation=cv2.INTER_NEAREST)
    m = cv2.copyMakeBorder(m, 2, 2, 2, 2, cv2.BORDER_CONSTANT, value=0)
    contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return np.zeros(n_feat)
    areas = [cv2.contourArea(k) for k in contours]
    best = int(np.argmax(areas)) if len(contours) > 1 else 0
    c = contours[best]
    area = max(areas[best], 1.0)
    hull_idx = cv2.convexHull(c, returnPoints=False)  # the hull's points are c[hull_idx]
    hull = c[hull_idx[:, 0]] if hull_idx is not None else c
    solidity = area / max(cv2.contourArea(hull), 1.0)
    perim = cv2.arcLength(c, True)
    x, y, w, h = cv2.boundingRect(c)
    extent = area / max(w * h, 1)
    mu = cv2.moments(c)
    # eigenvalues of the second-moment matrix [[a, b], [b, c]], in closed form
    a, b, c2 = (mu[k] / max(mu["m00"], 1) for k in ("mu20", "mu11", "mu02"))
    r = math.hypot(0.5 * (a - c2), b)
    elong = math.sqrt(max(0.5 * (a + c2) - r, 0.0) / max(0.5 * (a + c2) + r, 1e-9))
    scale = math.sqrt(area)
    depths = []
    if hull_idx is not None and len(hull_idx) > 3 and len(c) > 3:
        try:
            d = cv2.convexityDefects(c, hull_idx)
            if d is not None:
                depths = sorted((d.reshape(-1, 4)[:, 3] / 256.0 / scale).tolist(), reverse=True)
        except cv2.error:
            depths = []
    depths = (depths + [0.0] * 4)[:4]
    hu = cv2.HuMoments(mu).ravel()[:3]
    hu = -np.sign(hu) * np.log10(np.abs(hu) + 1e-12)
    occ = cv2.resize(m[y:y + h, x:x + w].astype(np.float32), (8, 8), interpolation=cv2.INTER_AREA)
    hog = orientation_histograms(m.astype(np.float32), max(m.shape), 16)
    hog = hog / max(hog.sum(), 1e-9)
    head = np.array([solidity, extent, elong, perim / scale, *depths, *hu, float(len(depths))])
    return np.concatenate([head, occ.ravel(), hog])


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
        self._kmeans = None
        self._fast = None
        self._sift = _Sift() if self.method == "sift_bow_svm" else None

    def _bow(self, desc: np.ndarray) -> np.ndarray:
        k = self._kmeans.n_clusters
        if len(desc) == 0:
            return np.zeros(k + 1)
        words = self._kmeans.predict(desc.astype(np.float32))
        h = np.bincount(words, minlength=k).astype(float)
        return np.append(h / h.sum(), np.log1p(len(desc)))

    def features(self, crops: list[np.ndarray]) -> np.ndarray:
        """Feature matrix of crops (after `fit` for the SIFT vocabulary)."""
        if self.method == "shape_svm":
            return np.array([shape_features(c) for c in crops])
        return np.array([self._bow(self._sift.descriptors(c)) for c in crops])

    def fit(self, crops: list[np.ndarray], labels: list[str], progress=None) -> PostureClassifier:
        """Train on crops with labels in CLASSES."""
        bad = sorted(set(labels) - set(CLASSES))
        if bad:
            raise PerceptionError(f"posture labels must be {' or '.join(CLASSES)}, got {bad}")
        if len(set(labels)) < 2:
            raise PerceptionError("posture training needs examples of both palm and fist")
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
            self._model = SVC(C=self.C, kernel="rbf", gamma="scale")
        else:
            X = np.array([shape_features(c) for c in it])
            self._model = make_pipeline(StandardScaler(), SVC(C=self.C, kernel="rbf", gamma="scale"))
        self._model.fit(X, y)
        self._fast = None
        self.meta.update(trained_on=len(labels), per_class={c: int((y == i).sum()) for i, c in
                                                            enumerate(CLASSES)},
                         train_s=round(time.time() - t0, 2))
        return self

    def _svm_numbers(self) -> tuple:
        """shape_svm's scaler and RBF SVM as arrays (evaluated without sklearn, which costs
        ~0.3 ms a call): mean, scale, support vectors, their |sv|^2, dual coefficients,
        intercept, gamma.
        """
        if self._fast is None:
            scaler, svc = self._model[0], self._model[-1]
            sv = np.ascontiguousarray(svc.support_vectors_)
            self._fast = (scaler.mean_, scaler.scale_, sv, np.einsum("ij,ij->i", sv, sv),
                          np.ascontiguousarray(svc.dual_coef_[0]), float(svc.intercept_[0]),
                          float(svc._gamma))
        return self._fast

    def _margin(self, x: np.ndarray) -> np.ndarray:
        """SVM decision values of feature rows x."""
        if self.method != "shape_svm":
            return self._model.decision_function(x)
        mean, scale, sv, sv2, coef, b, gamma = self._svm_numbers()
        z = (x - mean) / scale
        d2 = sv2[None, :] - 2 * z @ sv.T + np.einsum("ij,ij->i", z, z)[:, None]
        return np.exp(-gamma * np.maximum(d2, 0)) @ coef + b

    def predict(self, crop: np.ndarray) -> tuple[str, float]:
        """(label, confidence in [0.5, 1]) for one crop."""
        if self._model is None:
            raise PerceptionError("the posture classifier is not trained; fit or load a model")
        return self._label(self._margin(self.features([crop])))

    def predict_mask(self, mask: np.ndarray) -> tuple[str, float]:
        """`predict` for shape_svm from the hand's mask itself (what `hand_mask` finds in a
        crop whose background is 0): the tracker knows its hands' pixels, so no crop of
        the depth image is made and thresholded (~0.2 ms a hand).
        """
        if self.method != "shape_svm":
            raise PerceptionError(f"predict_mask needs a shape_svm model, this one is {self.method}")
        if self._model is None:
            raise PerceptionError("the posture classifier is not trained; fit or load a model")
        return self._label(self._margin(_mask_features(mask)[None, :]))

    def _label(self, margins: np.ndarray) -> tuple[str, float]:
        margin = float(margins[0])
        return CLASSES[int(margin > 0)], float(1.0 / (1.0 + np.exp(-2.0 * abs(margin))))

    def predict_many(self, crops: list[np.ndarray]) -> list[str]:
        """Labels of several crops."""
        if not crops:
            return []
        m = self._margin(self.features(crops))
        return [CLASSES[int(v > 0)] for v in m]

    # -- persistence -------------------------------------------------------------------------
    def save(self, path: Path) -> None:
        """Write the model with its metadata (format, method, classes)."""
        import joblib

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        joblib.dump({"format": MODEL_FORMAT, "kind": "posture", "method": self.method,
                     "classes": CLASSES, "vocabulary_size": self.vocabulary_size, "C": self.C,
                     "meta": self.meta, "model": self._model, "kmeans": self._kmeans}, path)

    @classmethod
    def load(cls, path: Path) -> PostureClassifier:
        """Read a model written by `save`; refuses other kinds or formats with a clear error."""
        import joblib

        path = Path(path)
        if not path.is_file():
            raise PerceptionError(f"no posture model at {path}")
        try:
            d = joblib.load(path)
        except Exception as exc:  # noqa: BLE001 - any unpickling problem
            raise PerceptionError(f"{path} is not a readable model: {exc}") from exc
        if not isinstance(d, dict) or d.get("kind") != "posture":
            raise PerceptionError(f"{path} is not a posture model")
        if d.get("format") != MODEL_FORMAT or tuple(d.get("classes", ())) != CLASSES:
            raise PerceptionError(f"{path} has model format {d.get('format')} / classes "
                                  f"{d.get('classes')}; this build reads format {MODEL_FORMAT}")
        obj = cls(d["method"], d["vocabulary_size"], d["C"], meta=d["meta"])
        obj._model, obj._kmeans, obj._fast = d["model"], d["kmeans"], None
        return obj


def hand_crop(image: np.ndarray, rows: np.ndarray, cols: np.ndarray, pad: int = 2) -> np.ndarray:
    """The hand's bounding box of `image` with everything but the hand's pixels set to 0."""
    if len(rows) == 0:
        return np.zeros((1, 1), np.float32)
    r0, r1, c0, c1 = _box(image.shape, rows, cols, pad)
    out = np.zeros((r1 - r0, c1 - c0), np.float32)
    out[rows - r0, cols - c0] = image[rows, cols]
    return out


def hand_crop_mask(shape: tuple[int, int], rows: np.ndarray, cols: np.ndarray,
                   pad: int = 2) -> np.ndarray:
    """The hand's pixels in the box `hand_crop` cuts from an image of this shape (bool)."""
    if len(rows) == 0:
        return np.zeros((1, 1), bool)
    r0, r1, c0, c1 = _box(shape, rows, cols, pad)
    out = np.zeros((r1 - r0, c1 - c0), bool)
    out[rows - r0, cols - c0] = True
    return out


def _box(shape, rows, cols, pad):
    return (max(rows.min() - pad, 0), min(rows.max() + pad + 1, shape[0]),
            max(cols.min() - pad, 0), min(cols.max() + pad + 1, shape[1]))
