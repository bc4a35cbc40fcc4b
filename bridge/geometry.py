"""Small geometry shared by perception and robot (which must not import each other)."""

from __future__ import annotations

import numpy as np


def ray_plane(origin: np.ndarray, direction: np.ndarray, z: float = 0.0) -> np.ndarray | None:
    """Where a ray meets the horizontal plane at height z [m] (None if it does not go down to it)."""
    if direction[2] > -1e-3:
        return None
    s = (z - origin[2]) / direction[2]
    return origin + s * direction if s > 0 else None
