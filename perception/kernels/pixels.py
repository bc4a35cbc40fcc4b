"""Per-pixel depth-difference features and the forest that reads them (Shotton et al.,
CVPR 2011: "Real-time human pose recognition in parts from single depth images").

A feature is the depth at one probe minus the depth at another, each probe offset from
the pixel by a vector given in metres at the pixel's range (so in pixels it shrinks as
1 / depth: the feature does not change with the person's distance or the camera's
resolution). A probe off the image or off the foreground reads `BACKGROUND_M`. A pair
with its second offset zero compares one probe with the pixel itself.

`pair_features` computes chosen pairs for training; `forest_probability` walks a
fitted forest whose split nodes name a pair each, without computing the others.
Depths in metres, offsets (k, 4) = (dx1, dy1, dx2, dy2) [m], image x right, y down.
"""

from __future__ import annotations

import numpy as np
from numba import njit

BACKGROUND_M = 8.0  # what a probe off the person reads [m]


@njit(cache=True, nogil=True, inline="always")
def _probe(depth, fg, r0, c0, sx, sy, ox, oy):
    """The depth at the probe offset (ox, oy) [m] from pixel (r0, c0), whose metre at its
    range is (sx, sy) px; `BACKGROUND_M` off the image or the foreground.
    """
    h, w = depth.shape
    c = c0 + int(round(ox * sx))
    r = r0 + int(round(oy * sy))
    if r < 0 or r >= h or c < 0 or c >= w or not fg[r, c]:
        return BACKGROUND_M
    return depth[r, c]


@njit(cache=True, nogil=True)
def pair_features(depth, fg, rows, cols, z, offsets, fx, fy):
    """(n, k) float32: for each pixel (rows, cols, range z [m]) every offset pair's
    depth difference [m].
    """
    n, k = len(rows), len(offsets)
    out = np.empty((n, k), np.float32)
    for i in range(n):
        zi = max(z[i], 0.3)
        sx, sy = fx / zi, fy / zi
        for j in range(k):
            a = _probe(depth, fg, rows[i], cols[i], sx, sy, offsets[j, 0], offsets[j, 1])
            b = _probe(depth, fg, rows[i], cols[i], sx, sy, offsets[j, 2], offsets[j, 3])
            out[i, j] = np.float32(a - b)
    return out


@njit(cache=True, nogil=True)
def forest_probability(depth, fg, rows, cols, z, offsets, fx, fy, nodes, roots):
    """(n,) the forest's mean leaf value per pixel. `nodes` (m, 5) float64 rows
    [pair, threshold, left, right, value] (left = -1 at a leaf; a feature <= threshold
    goes left), `roots` the first node of each tree.
    """
    out = np.zeros(len(rows))
    for i in range(len(rows)):
        zi = max(z[i], 0.3)
        sx, sy = fx / zi, fy / zi
        s = 0.0
        for t in range(len(roots)):
            n = roots[t]
            while nodes[n, 2] >= 0:
                j = int(nodes[n, 0])
                a = _probe(depth, fg, rows[i], cols[i], sx, sy, offsets[j, 0], offsets[j, 1])
                b = _probe(depth, fg, rows[i], cols[i], sx, sy, offsets[j, 2], offsets[j, 3])
                n = int(nodes[n, 2]) if np.float32(a - b) <= nodes[n, 1] else int(nodes[n, 3])
            s += nodes[n, 4]
        out[i] = s / max(len(roots), 1)
    return out


@njit(cache=True, nogil=True)
def hand_modes(points, p, min_p, radius, suppress, max_n):
    """Up to `max_n` (x, y, z, mass) of the densest places of hand pixels: among the points
    (n, 3) with probability `p` above `min_p`, the one with the most probability within
    `radius` [m], moved three times to the probability-weighted mean within `radius`
    (mean shift); its mass is that sum. The points within `suppress` of it are then
    taken out and the next one is looked for.
    """
    sel = np.nonzero(p > min_p)[0]
    n = len(sel)
    r2, s2 = radius * radius, suppress * suppress
    dens = np.zeros(n)
    for a in range(n):
        for b in range(n):
            d = 0.0
            for j in range(3):
                d += (points[sel[a], j] - points[sel[b], j]) ** 2
            if d < r2:
                dens[a] += p[sel[b]]
    alive = np.ones(n, np.bool_)
    out = np.zeros((max_n, 4))
    k = 0
    while k < max_n:
        best, most = -1, 0.0
        for a in range(n):
            if alive[a] and dens[a] > most:
                most, best = dens[a], a
        if best < 0:
            break
        c = points[sel[best]].copy()
        w = 0.0
        mass = 0.0
        for _ in range(3):
            acc = np.zeros(3)
            w = 0.0
            for b in range(n):
                d = 0.0
                for j in range(3):
                    d += (points[sel[b], j] - c[j]) ** 2
                if d < r2:
                    acc += p[sel[b]] * points[sel[b]]
                    w += p[sel[b]]
            if w <= 0.0:
                break
            c, mass = acc / w, w
        out[k, :3] = c
        out[k, 3] = mass
        for b in range(n):
            d = 0.0
            for j in range(3):
                d += (points[sel[b], j] - c[j]) ** 2
            if d < s2:
                alive[b] = False
        k += 1
    return out[:k]
