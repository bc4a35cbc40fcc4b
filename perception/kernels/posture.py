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


@njit(cache=True, nogil=True)
def _cholesky_solve(G, b, k):
    """Solve G[:k, :k] x = b[:k] for a symmetric positive definite G by its Cholesky
    factor: (x, ok), ok False when a pivot is not clearly positive (a rank-deficient fit).
    """
    L = np.zeros((k, k))
    x = np.zeros(k)
    for j in range(k):
        d = G[j, j]
        for m in range(j):
            d -= L[j, m] * L[j, m]
        if not d > 1e-10 * G[j, j] or G[j, j] <= 0.0:
            return x, False
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, k):
            v = G[i, j]
            for m in range(j):
                v -= L[i, m] * L[j, m]
            L[i, j] = v / L[j, j]
    for i in range(k):  # L y = b, then L^T x = y
        v = b[i]
        for m in range(i):
            v -= L[i, m] * x[m]
        x[i] = v / L[i, i]
    for i in range(k - 1, -1, -1):
        v = x[i]
        for m in range(i + 1, k):
            v -= L[m, i] * x[m]
        x[i] = v / L[i, i]
    return x, True


@njit(cache=True, nogil=True)
def relief(rows, cols, z):
    """`posture_features.depth_relief` of values z at pixels (rows, cols), n >= 6: RMS
    residual of the fitted plane, 10-90 % spread, the quadric's c_xx + c_yy, its slope,
    the median, the quadric's RMS residual (float64 [6]). The two least-squares fits
    solve their normal equations, gathered in one pass (LAPACK's least squares, kept for
    a rank-deficient set of pixels such as a single row, took ~25 us a hand); in numpy
    the fits and the percentiles took ~0.13 ms.
    """
    n = len(z)
    unit = math.sqrt(n)
    rm = 0.0
    cm = 0.0
    for i in range(n):
        rm += rows[i]
        cm += cols[i]
    rm /= n
    cm /= n
    A = np.empty((n, 6))
    G = np.zeros((6, 6))
    b = np.zeros(6)
    for i in range(n):
        x = (cols[i] - cm) / unit
        y = (rows[i] - rm) / unit
        A[i, 0] = x
        A[i, 1] = y
        A[i, 2] = 1.0
        A[i, 3] = x * x
        A[i, 4] = y * y
        A[i, 5] = x * y
        for j in range(6):
            b[j] += A[i, j] * z[i]
            for m in range(j + 1):
                G[j, m] += A[i, j] * A[i, m]
    for j in range(6):
        for m in range(j):
            G[m, j] = G[j, m]
    quad, ok_q = _cholesky_solve(G, b, 6)
    plane, ok_p = _cholesky_solve(G, b, 3)
    if not (ok_q and ok_p):
        quad = np.linalg.lstsq(A, z)[0]
        plane = np.linalg.lstsq(np.ascontiguousarray(A[:, :3]), z)[0]
    rp = 0.0
    rq = 0.0
    for i in range(n):
        ep = z[i] - (A[i, 0] * plane[0] + A[i, 1] * plane[1] + plane[2])
        eq = z[i]
        for j in range(6):
            eq -= A[i, j] * quad[j]
        rp += ep * ep
        rq += eq * eq
    q = np.percentile(z, np.array([10.0, 50.0, 90.0]))
    out = np.empty(6)
    out[0] = math.sqrt(rp / n)
    out[1] = q[2] - q[0]
    out[2] = quad[3] + quad[4]
    out[3] = math.hypot(quad[0], quad[1])
    out[4] = q[1]
    out[5] = math.sqrt(rq / n)
    return out


@njit(cache=True, nogil=True)
def relative_relief(rows, cols, v):
    """`relief` of values v divided by their median, then the 10, 25, 75 and 90 %
    quantiles of v / median (float64 [10]); zeros when the median is not positive.
    """
    out = np.zeros(10)
    med = np.median(v)
    if med <= 0:
        return out
    rel = v / med
    out[:6] = relief(rows, cols, rel)
    out[6:] = np.percentile(rel, np.array([10.0, 25.0, 75.0, 90.0]))
    return out
