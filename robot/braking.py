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


@njit(cache=True, nogil=True)
def _phases(v: float, a: float, a_max: float, j_max: float):
    """`rest_position`'s braking phases: (sign, v, a mirrored, peak deceleration, t1, v1,
    t2, v2, t3): jerk -j_max for t1 to the peak, the peak held for t2, jerk back for t3.
    """
    J, A = j_max, a_max
    sign = 1.0 if v + a * abs(a) / (2.0 * J) >= 0.0 else -1.0
    v, a = sign * v, sign * a
    peak = math.sqrt(max(a * a / 2.0 + v * J, 0.0))
    trapezoid = peak > A
    if trapezoid:
        peak = A
    t1 = max((a + peak) / J, 0.0)
    v1 = v + a * t1 - J * t1 * t1 / 2.0
    if trapezoid:
        v2 = peak * peak / (2.0 * J)
        t2 = max((v1 - v2) / max(peak, 1e-300), 0.0)
    else:
        v2, t2 = v1, 0.0
    return sign, v, a, peak, t1, v1, t2, v2, peak / J


@njit(cache=True, nogil=True)
def brake_position_at(p: float, v: float, a: float, a_max: float, j_max: float, t: float) -> float:
    """Position of one axis `t` seconds into the braking of `rest_position`."""
    J = j_max
    sign, v, a, peak, t1, v1, t2, v2, t3 = _phases(v, a, a_max, j_max)
    if t <= t1:
        return p + sign * (v * t + a * t * t / 2.0 - J * t ** 3 / 6.0)
    d1 = v * t1 + a * t1 * t1 / 2.0 - J * t1 ** 3 / 6.0
    tau = t - t1
    if tau <= t2:
        return p + sign * (d1 + v1 * tau - peak * tau * tau / 2.0)
    d2 = v1 * t2 - peak * t2 * t2 / 2.0
    tau = min(tau - t2, t3)
    return p + sign * (d1 + d2 + v2 * tau - peak * tau * tau / 2.0 + J * tau ** 3 / 6.0)


@njit(cache=True, nogil=True)
def brake_duration(v: float, a: float, a_max: float, j_max: float) -> float:
    """How long the braking of `rest_position` takes [s] (one axis)."""
    phases = _phases(v, a, a_max, j_max)
    return phases[4] + phases[6] + phases[8]


@njit(cache=True, nogil=True)
def brake_path(p, v, a, a_max, j_max, fractions, out):
    """Where every axis is at `fractions` (of the longest axis' braking time) into a
    brake from now: row i of `out` (len(fractions) x axes) at fractions[i].
    """
    n = p.shape[0]
    T = 0.0
    for i in range(n):
        T = max(T, brake_duration(v[i], a[i], a_max[i], j_max[i]))
    for k in range(fractions.shape[0]):
        for i in range(n):
            out[k, i] = brake_position_at(p[i], v[i], a[i], a_max[i], j_max[i], fractions[k] * T)
