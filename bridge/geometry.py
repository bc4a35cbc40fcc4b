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


def rot_x(a: float) -> np.ndarray:
    """The rotation by `a` [rad] about x (a 3x3 matrix)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """The rotation by `a` [rad] about y (a 3x3 matrix)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """The rotation by `a` [rad] about z (a 3x3 matrix)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quat_xyzw_from_matrix(R: np.ndarray) -> tuple[float, float, float, float]:
    """A rotation matrix as a unit quaternion (x, y, z, w).

    Markley's method, as SciPy's `Rotation.from_matrix(R).as_quat()` computes it (the
    same numbers and sign): the largest of the trace and the diagonal picks the
    component computed first, so no square root of a small number is taken.
    """
    r = np.asarray(R, dtype=float)
    d = (r[0, 0], r[1, 1], r[2, 2], r[0, 0] + r[1, 1] + r[2, 2])
    c = max(range(4), key=d.__getitem__)
    q = [0.0, 0.0, 0.0, 0.0]
    if c == 3:
        q = [r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1], 1.0 + d[3]]
    else:
        i, j, k = c, (c + 1) % 3, (c + 2) % 3
        q[i] = 1.0 - d[3] + 2.0 * r[i, i]
        q[j] = r[j, i] + r[i, j]
        q[k] = r[k, i] + r[i, k]
        q[3] = r[k, j] - r[j, k]
    n = math.sqrt(sum(v * v for v in q))
    return (float(q[0] / n), float(q[1] / n), float(q[2] / n), float(q[3] / n))


def matrix_from_quat_xyzw(quat_xyzw) -> np.ndarray:
    """The rotation matrix of quaternion (x, y, z, w), normalised first."""
    x, y, z, w = (float(v) for v in quat_xyzw)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
