"""Small geometry shared by perception and robot (which must not import each other)."""

from __future__ import annotations

import numpy as np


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
    a = pts[:-1]
    ab = pts[1:] - a
    w = np.reshape(p, (-1, 1, 3)) - a  # (m, n - 1, 3)
    t = (w * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12)
    t = np.minimum(np.maximum(t, 0.0), 1.0)
    off = w - t[..., None] * ab
    return float(np.sqrt((off * off).sum(-1).min()))
