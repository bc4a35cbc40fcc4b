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


@njit(cache=True, nogil=True)
def _probe(depth, fg, r0, c0, z, ox, oy, fx, fy):
    h, w = depth.shape
    c = c0 + int(round(ox * fx / z))
    r = r0 + int(round(oy * fy / z))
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
        for j in range(k):
            a = _probe(depth, fg, rows[i], cols[i], zi, offsets[j, 0], offsets[j, 1], fx, fy)
            b = _probe(depth, fg, rows[i], cols[i], zi, offsets[j, 2], offsets[j, 3], fx, fy)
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
        s = 0.0
        for t in range(len(roots)):
            n = roots[t]
            while nodes[n, 2] >= 0:
                j = int(nodes[n, 0])
                a = _probe(depth, fg, rows[i], cols[i], zi, offsets[j, 0], offsets[j, 1], fx, fy)
                b = _probe(depth, fg, rows[i], cols[i], zi, offsets[j, 2], offsets[j, 3], fx, fy)
                n = int(nodes[n, 2]) if np.float32(a - b) <= nodes[n, 1] else int(nodes[n, 3])
            s += nodes[n, 4]
        out[i] = s / max(len(roots), 1)
    return out
