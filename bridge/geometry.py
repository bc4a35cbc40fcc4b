"""Small geometry shared by perception and robot (which must not import each other)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def ray_plane(origin: np.ndarray, direction: np.ndarray, z: float = 0.0) -> np.ndarray | None:
    """Where a ray meets the horizontal plane at height z [m] (None if it does not go down to it)."""
    if direction[2] > -1e-3:
        return None
    s = (z - origin[2]) / direction[2]
    return origin + s * direction if s > 0 else None


def polyline_distance(p: np.ndarray, pts: np.ndarray) -> float:
    """Distance [m] from point p (3,), or the nearest of points p (m, 3), to the polyline
    through pts (n, 3), e.g. an arm's axis.
    """
    return _polyline_distance(np.reshape(np.asarray(p, dtype=float), (-1, 3)),
                              np.asarray(pts, dtype=float))


@njit(cache=True, nogil=True)
def _polyline_distance(points, pts):
    """The smallest distance between a point and a segment (compiled: the robot cell
    calls it every control tick, where numpy took ~20 array operations).
    """
    best = np.inf
    for i in range(points.shape[0]):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        for s in range(pts.shape[0] - 1):
            ax, ay, az = pts[s, 0], pts[s, 1], pts[s, 2]
            bx, by, bz = pts[s + 1, 0] - ax, pts[s + 1, 1] - ay, pts[s + 1, 2] - az
            wx, wy, wz = px - ax, py - ay, pz - az
            t = (wx * bx + wy * by + wz * bz) / max(bx * bx + by * by + bz * bz, 1e-12)
            t = min(max(t, 0.0), 1.0)
            ox, oy, oz = wx - t * bx, wy - t * by, wz - t * bz
            best = min(best, ox * ox + oy * oy + oz * oz)
    return math.sqrt(best)
