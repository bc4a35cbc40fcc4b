"""Compiled (numba) gradient-orientation histograms of the posture features.

One pass over the image computes its Sobel gradient (3x3, borders reflected as in
OpenCV's default), and adds each pixel's gradient magnitude to the bin of its
unsigned orientation in its cell's histogram. As numpy (two Sobels, hypot, a mask,
arctan2, a modulo, a bincount) it took ~0.12 ms a histogram, two per hand and frame.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def orientation_histograms(img, cell, bins):
    """Histograms of a float32 image's gradient orientations, one per `cell` x `cell` block
    (row-major, blocks of the last row/column may be partial), `bins` bins over [0, pi)
    each, weighted by the gradient magnitude; flattened (block, bin) as float64.
    """
    h, w = img.shape
    kr = (h + cell - 1) // cell
    kc = (w + cell - 1) // cell
    out = np.zeros(kr * kc * bins)
    for r in range(h):
        r0 = r - 1 if r > 0 else min(1, h - 1)  # BORDER_REFLECT_101
        r2 = r + 1 if r < h - 1 else max(h - 2, 0)
        for c in range(w):
            c0 = c - 1 if c > 0 else min(1, w - 1)
            c2 = c + 1 if c < w - 1 else max(w - 2, 0)
            gx = (float(img[r0, c2]) + 2.0 * float(img[r, c2]) + float(img[r2, c2])
                  - float(img[r0, c0]) - 2.0 * float(img[r, c0]) - float(img[r2, c0]))
            gy = (float(img[r2, c0]) + 2.0 * float(img[r2, c]) + float(img[r2, c2])
                  - float(img[r0, c0]) - 2.0 * float(img[r0, c]) - float(img[r0, c2]))
            mag = math.sqrt(gx * gx + gy * gy)
            if mag > 0.0:
                a = math.atan2(gy, gx)  # [-pi, pi] -> [0, pi), as a % pi (faster)
                if a < 0.0:
                    a += math.pi
                if a >= math.pi:
                    a -= math.pi
                frac = a / math.pi
                b = min(int(frac * bins), bins - 1)
                out[((r // cell) * kc + c // cell) * bins + b] += mag
    return out

