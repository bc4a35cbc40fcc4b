"""The features of a hand crop the palm/fist classifiers use (`perception.posture.classifier`).

- `hand_mask`: the hand's pixels of a crop (background 0, or Otsu's threshold);
- `shape_features`: silhouette numbers (solidity, convexity defects, extent,
  elongation, Hu moments, 8x8 occupancy, orientation histogram), a 4x4-cell HOG
  of the mask and the relief of the crop's values over the hand (`depth_relief`);
- `amplitude_features`: the relief and spread of the amplitude (greyscale) image
  over the hand, relative to its median: how the surface is shaded, which the
  amplitude shows far more cleanly than the depth does (a ToF camera's range noise
  is its amplitude's relative noise times ~1.2 m);
- `hand_crop` / `hand_crop_mask`: a hand's box of an image from its pixels.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from perception.errors import PerceptionError
from perception.kernels.posture import orientation_histograms, relative_relief, relief

# bump when the features change (a posture or centre model trained on others is refused):
# 2: orientation histograms in float64; 3: + the crop's relief; 4: + the amplitude features
FEATURE_FORMAT = 4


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


HOG_SIZE, HOG_CELL = 64, 8  # the crop is padded square and resized to this; cell [px]


def image_hog(crop: np.ndarray) -> np.ndarray:
    """HOG of the whole crop (scikit-image's, Dalal & Triggs: 9 orientations, 8 px cells,
    2x2-cell blocks, L2-Hys): the crop made 8-bit (`to_u8`), padded square and resized to
    `HOG_SIZE`. 1764 numbers. The gradients of the image, not of a mask: it needs no
    segmentation, so it reads photos on cluttered backgrounds as well as depth crops.
    """
    from skimage.feature import hog

    g = _square(to_u8(crop).astype(np.float32), HOG_SIZE)
    return hog(g, orientations=9, pixels_per_cell=(HOG_CELL, HOG_CELL), cells_per_block=(2, 2),
               block_norm="L2-Hys", feature_vector=True)


def shape_features(crop: np.ndarray) -> np.ndarray:
    """The `shape_svm` feature vector of one crop (fixed length): silhouette + mask HOG +
    the relief of the crop's values over the hand.
    """
    a = _to_float(crop)
    mask = hand_mask(a)
    return np.concatenate([_silhouette(mask), mask_hog(mask), depth_relief(mask, a)])


def pixel_features(image: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """`shape_features` of the crop `hand_crop(image, rows, cols)`, from the hand's own pixels
    (no threshold finds them again).
    """
    mask = hand_crop_mask(image.shape, rows, cols)
    crop = hand_crop(image, rows, cols)
    return np.concatenate([_silhouette(mask), mask_hog(mask), depth_relief(mask, crop)])


N_RELIEF = 6


def depth_relief(mask: np.ndarray, values: np.ndarray) -> np.ndarray:
    """How the crop's values (depth in metres, or brightness) vary over the hand's pixels:
    RMS residual of a fitted plane, 10-90 % spread, the quadric's curvature (c_xx + c_yy),
    its slope, the median, and the quadric's RMS residual. Pixel coordinates are measured
    in units of sqrt(hand area), so the numbers do not depend on the camera's focal length.
    """
    rows, cols = np.nonzero(mask)
    if len(rows) < 6:
        return np.zeros(N_RELIEF)
    return relief(rows, cols, values[rows, cols].astype(np.float64))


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


N_AMPLITUDE = N_RELIEF + 4


def amplitude_features(depth_crop: np.ndarray, amplitude_crop: np.ndarray) -> np.ndarray:
    """`amplitude_relief` over the hand that `hand_mask` finds in the depth crop."""
    d, a = _to_float(depth_crop), _to_float(amplitude_crop)
    if d.shape != a.shape:
        raise PerceptionError(f"the amplitude crop is {a.shape} but the depth crop is {d.shape}")
    return amplitude_relief(hand_mask(d), a)


def amplitude_pixel_features(amplitude: np.ndarray, rows: np.ndarray, cols: np.ndarray
                             ) -> np.ndarray:
    """`amplitude_features` of the hand's box of a whole amplitude image, from its pixels
    (read where they are: no crop is cut; no reading counts as 0, as in a crop).
    """
    if len(rows) < 6:
        return np.zeros(N_AMPLITUDE)
    v = np.asarray(amplitude[rows, cols], dtype=np.float64)
    v[~np.isfinite(v)] = 0.0
    return relative_relief(rows, cols, v)


def amplitude_relief(mask: np.ndarray, amplitude: np.ndarray) -> np.ndarray:
    """`depth_relief` of the amplitude divided by its median over the hand, and its 10, 25,
    75 and 90 % quantiles (scale-free: any greyscale unit, any range).
    """
    rows, cols = np.nonzero(mask)
    if len(rows) < 6:
        return np.zeros(N_AMPLITUDE)
    return relative_relief(rows, cols, amplitude[rows, cols].astype(np.float64))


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
