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
    """Distance [m] from point p to the polyline through pts (n, 3), e.g. an arm's axis."""
    a, b = pts[:-1], pts[1:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12),
                0.0, 1.0)
    return float(np.min(np.linalg.norm(a + t[:, None] * ab - p, axis=1)))
