"""Where a jerk-limited axis comes to rest if it brakes as hard as it may, now.

Used by the trajectory's safety filter: a state is safe when this stop
position lies inside the position limits; braking from a safe state stays
safe, so by induction the commanded positions never leave the limits.
"""

from __future__ import annotations

import numpy as np


def stop_position(
    p: np.ndarray, v: np.ndarray, a: np.ndarray, a_max: np.ndarray, j_max: np.ndarray
) -> np.ndarray:
    """Rest position of each axis under time-optimal braking (vectorized).

    The profile ramps the acceleration at -j_max to a peak deceleration
    (at most a_max), holds it if needed, and ramps back to zero exactly as
    the velocity reaches zero. Requires |a| <= a_max.

    Args:
        p: positions; v: velocities; a: accelerations (per axis).
        a_max: acceleration limits (> 0); j_max: jerk limits (> 0).
    """
    # Brake against the velocity the axis reaches once its acceleration is zeroed.
    v_zero_acc = v + a * np.abs(a) / (2.0 * j_max)
    sign = np.where(v_zero_acc >= 0.0, 1.0, -1.0)
    v, a = sign * v, sign * a  # mirrored: now braking means negative acceleration
    J, A = j_max, a_max
    peak = np.sqrt(np.maximum(a * a / 2.0 + v * J, 0.0))
    trapezoid = peak > A
    peak = np.where(trapezoid, A, peak)
    t1 = np.maximum((a + peak) / J, 0.0)
    d1 = v * t1 + a * t1**2 / 2.0 - J * t1**3 / 6.0
    v1 = v + a * t1 - J * t1**2 / 2.0
    t3 = peak / J
    v2 = np.where(trapezoid, peak * peak / (2.0 * J), v1)  # velocity left for the last ramp
    t2 = np.where(trapezoid, np.maximum((v1 - v2) / np.maximum(peak, 1e-300), 0.0), 0.0)
    d2 = v1 * t2 - peak * t2**2 / 2.0
    d3 = v2 * t3 - peak * t3**2 / 2.0 + J * t3**3 / 6.0
    return p + sign * (d1 + d2 + d3)
