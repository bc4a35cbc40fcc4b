"""Compiled (numba) per-pixel passes of the tracker: foreground and the subsampled grid.

Each replaces half a dozen whole-image numpy expressions (and their temporaries)
by one pass over the pixels; `HandTracker` documents what they compute.
"""

from __future__ import annotations

import cv2
import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def foreground(median, raw, near_m, far_m, up_col, up_row, floor_min, use_floor,
               background, bg_limit, use_bg):
    """The filtered depth (the median where it has a reading, else the raw depth: thin
    parts keep theirs) and the foreground: inside (near_m, far_m), above the floor (when
    use_floor: world height depth * (up_col[c] + up_row[r]) > floor_min, the two terms
    splitting the world height per unit depth of each pixel's ray by column and row, so
    no per-pixel ray image is read) and, where a background is known (background > 0,
    when use_bg), nearer than bg_limit.
    """
    h, w = raw.shape
    depth = np.empty((h, w), np.float32)
    fg = np.empty((h, w), np.bool_)
    for r in range(h):
        ur = up_row[r] if use_floor else 0.0
        for c in range(w):
            d = median[r, c]
            if not d > 0:
                d = raw[r, c]
            depth[r, c] = d
            ok = d > near_m and d < far_m
            if ok and use_floor:
                ok = d * (up_col[c] + ur) > floor_min
            if ok and use_bg:
                ok = background[r, c] <= 0 or d < bg_limit[r, c]
            fg[r, c] = ok
    return depth, fg


@njit(cache=True, nogil=True)
def grid_geometry(depth, fg, rays, stride, up, height_offset, lateral):
    """Every `stride`-th pixel: its camera-frame point (hg, wg, 3) [m], its height along
    `up` plus `height_offset`, its coordinate along `lateral`, and its foreground flag.
    """
    h, w = depth.shape
    hg = (h + stride - 1) // stride
    wg = (w + stride - 1) // stride
    pts = np.empty((hg, wg, 3))
    height = np.empty((hg, wg))
    lat = np.empty((hg, wg))
    mask = np.empty((hg, wg), np.bool_)
    for i in range(hg):
        r = i * stride
        for j in range(wg):
            c = j * stride
            d = depth[r, c]
            x = rays[r, c, 0] * d
            y = rays[r, c, 1] * d
            z = rays[r, c, 2] * d
            pts[i, j, 0] = x
            pts[i, j, 1] = y
            pts[i, j, 2] = z
            height[i, j] = x * up[0] + y * up[1] + z * up[2] + height_offset
            lat[i, j] = x * lateral[0] + y * lateral[1] + z * lateral[2]
            mask[i, j] = fg[r, c]
    return pts, height, lat, mask


_F32_MAX = np.float32(np.finfo(np.float32).max)


@njit(cache=True, nogil=True)
def finite_depth(depth):
    """np.nan_to_num of a float32 image (NaN -> 0, +-inf -> +-float32 max) in one pass
    (numpy's takes ~4 ms at 640x480: a pass per kind of value).
    """
    h, w = depth.shape
    out = np.empty((h, w), np.float32)
    for r in range(h):
        for c in range(w):
            v = depth[r, c]
            if np.isnan(v):
                v = 0.0
            elif v > _F32_MAX:
                v = _F32_MAX
            elif v < -_F32_MAX:
                v = -_F32_MAX
            out[r, c] = v
    return out


@njit(cache=True, nogil=True)
def masked_median(values, mask):
    """np.median(values[mask]) of 1-D arrays (NaN when mask selects nothing), without
    the gathered copy and numpy's call overheads (~0.13 ms for a few thousand values).
    """
    n = 0
    for i in range(values.shape[0]):
        n += mask[i]
    sel = np.empty(n)
    j = 0
    for i in range(values.shape[0]):
        if mask[i]:
            sel[j] = values[i]
            j += 1
    return np.median(sel) if n else np.nan


@njit(cache=True, nogil=True)
def noise_at_1m(raw, median, rows, cols):
    """1.4826 x the median of |raw - median| / median^2 over the pixels (rows, cols) with a
    filtered reading (float32 arithmetic, as numpy's on these images; 0 when none has
    one): `HandTracker._noise_1m` without its gathered copies (~0.15 ms a frame).
    """
    sel = np.empty(rows.shape[0], np.float32)
    n = 0
    for i in range(rows.shape[0]):
        z = median[rows[i], cols[i]]
        if z > 0:
            sel[n] = abs(raw[rows[i], cols[i]] - z) / (z * z)
            n += 1
    return 1.4826 * float(np.median(sel[:n])) if n else 0.0


def components(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """8-connected parts of a 2-D mask: (labels, area of each label, label 0 the
    background). cv2's connectedComponentsWithStats costs ~65 us on an 86x112 grid, its
    labels alone ~12 us, and the areas are a bincount.
    """
    n, lab = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    return lab, np.bincount(lab.ravel(), minlength=n)


def one_cv_thread() -> None:
    """Make OpenCV run every call on the calling thread (process-wide). On these small
    images its thread pool costs more than it gives: side by side at 224x171 (5 mm, a
    frame rendered between two, three runs each) 3.45-3.91 ms p50 a frame with it and
    2.90-3.57 without; at 640x480 no difference (6.5-7.2 and 6.6). The budget is one
    core anyway.
    """
    if cv2.getNumThreads() != 1:
        cv2.setNumThreads(1)
