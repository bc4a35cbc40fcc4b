"""Where a jerk-limited axis comes to rest if it brakes as hard as it may, now.

Used by the trajectory's safety filter: a state is safe when this stop
position lies inside the position limits; braking from a safe state stays
safe, so by induction the commanded positions never leave the limits.
"""

from __future__ import annotations

import math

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


def unsafe_axes(p: list[float], v: list[float], a: list[float], a_max: list[float],
                j_max: list[float], lo: list[float], hi: list[float]) -> list[int]:
    """Indices of the axes whose rest position under maximal braking (as `stop_position`)
    lies outside [lo, hi]. Plain floats: for the 8 axes of a control tick this is several
    times faster than the array version (whose every operation costs a numpy call)."""
    out = []
    for i in range(len(p)):
        vi, ai, J, A = v[i], a[i], j_max[i], a_max[i]
        sign = 1.0 if vi + ai * abs(ai) / (2.0 * J) >= 0.0 else -1.0
        vi, ai = sign * vi, sign * ai
        peak = math.sqrt(max(ai * ai / 2.0 + vi * J, 0.0))
        trapezoid = peak > A
        if trapezoid:
            peak = A
        t1 = max((ai + peak) / J, 0.0)
        d1 = vi * t1 + ai * t1 * t1 / 2.0 - J * t1 ** 3 / 6.0
        v1 = vi + ai * t1 - J * t1 * t1 / 2.0
        t3 = peak / J
        if trapezoid:
            v2 = peak * peak / (2.0 * J)
            t2 = max((v1 - v2) / max(peak, 1e-300), 0.0)
        else:
            v2, t2 = v1, 0.0
        d2 = v1 * t2 - peak * t2 * t2 / 2.0
        d3 = v2 * t3 - peak * t3 * t3 / 2.0 + J * t3 ** 3 / 6.0
        stop = p[i] + sign * (d1 + d2 + d3)
        if stop > hi[i] or stop < lo[i]:
            out.append(i)
    return out
