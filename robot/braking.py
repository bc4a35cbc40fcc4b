"""Where a jerk-limited axis comes to rest if it brakes as hard as it may, now.

Used by the trajectory's safety filter: a state is safe when this stop
position lies inside the position limits; braking from a safe state stays
safe, so by induction the commanded positions never leave the limits.
Compiled (numba): the control tick checks its 8 axes every period, where each numpy
call on a small array, or each Python float operation, costs more than the arithmetic.
A kernel here calls only kernels of this file (numba re-validates a cached kernel
against its own file only).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def rest_position(p: float, v: float, a: float, a_max: float, j_max: float) -> float:
    """Rest position of one axis under time-optimal braking.

    The profile ramps the acceleration at -j_max to a peak deceleration
    (at most a_max), holds it if needed, and ramps back to zero exactly as
    the velocity reaches zero. Requires |a| <= a_max. Plain floats: the
    control tick calls this for each of its 8 axes, where every numpy call on
    a small array costs more than this whole function.

    Args:
        p: position.
        v: velocity.
        a: acceleration.
        a_max: acceleration limit (> 0).
        j_max: jerk limit (> 0).
    """
    J, A = j_max, a_max
    # Brake against the velocity the axis reaches once its acceleration is zeroed.
    sign = 1.0 if v + a * abs(a) / (2.0 * J) >= 0.0 else -1.0
    v, a = sign * v, sign * a  # mirrored: now braking means negative acceleration
    peak = math.sqrt(max(a * a / 2.0 + v * J, 0.0))
    trapezoid = peak > A
    if trapezoid:
        peak = A
    t1 = max((a + peak) / J, 0.0)
    d1 = v * t1 + a * t1 * t1 / 2.0 - J * t1 ** 3 / 6.0
    v1 = v + a * t1 - J * t1 * t1 / 2.0
    t3 = peak / J
    if trapezoid:  # velocity left for the last ramp, after holding the peak for t2
        v2 = peak * peak / (2.0 * J)
        t2 = max((v1 - v2) / max(peak, 1e-300), 0.0)
    else:
        v2, t2 = v1, 0.0
    d2 = v1 * t2 - peak * t2 * t2 / 2.0
    d3 = v2 * t3 - peak * t3 * t3 / 2.0 + J * t3 ** 3 / 6.0
    return p + sign * (d1 + d2 + d3)


@njit(cache=True, nogil=True)
def stop_position(p, v, a, a_max, j_max):
    """`rest_position` of each axis (float arrays of equal length)."""
    out = np.empty(p.shape[0])
    for i in range(p.shape[0]):
        out[i] = rest_position(p[i], v[i], a[i], a_max[i], j_max[i])
    return out


@njit(cache=True, nogil=True)
def rest_reach(v: float, a: float, a_max: float, j_max: float) -> float:
    """An upper bound on |rest_position - p| that costs a few float operations.

    While braking, the speed never exceeds vm = |v| + a^2 / (2 j_max) (what the axis
    gains while its acceleration is ramped away) and the stop takes at most
    (|a| + 2 a_max) / j_max for the two ramps plus vm / a_max at the peak deceleration,
    so the axis travels at most vm times that time.
    """
    vm = abs(v) + a * a / (2.0 * j_max)
    return vm * ((abs(a) + 2.0 * a_max) / j_max + vm / a_max)


@njit(cache=True, nogil=True)
def unsafe_axes(p, v, a, a_max, j_max, lo, hi, unsafe):
    """Flag in `unsafe` (bool array) the axes whose `rest_position` lies outside [lo, hi]
    and return how many there are (all float arrays of equal length).

    An axis whose `rest_reach` keeps it inside needs no exact braking profile (most
    axes on most ticks: an arm seldom moves near its limits).
    """
    count = 0
    for i in range(p.shape[0]):
        unsafe[i] = False
        reach = rest_reach(v[i], a[i], a_max[i], j_max[i])
        if lo[i] <= p[i] - reach and p[i] + reach <= hi[i]:
            continue
        rest = rest_position(p[i], v[i], a[i], a_max[i], j_max[i])
        if rest > hi[i] or rest < lo[i]:
            unsafe[i] = True
            count += 1
    return count
