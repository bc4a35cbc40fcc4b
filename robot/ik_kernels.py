"""Compiled (numba) arithmetic of the IK step: the damped least-squares solve and its bounds.

The control tick solves a 6x6 (or 3x3) system on 7-vectors; as numpy expressions that
was ~40 calls of 1-3 us each, every one dominated by the call, not the arithmetic.
Here each is a loop over the joints and a Cholesky factorisation written out for the
small task-space matrix. `robot.ik` documents what is computed; these kernels call only
kernels of this file (numba re-validates a cached kernel against its own file only).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _solve_spd(A, b, x):
    """Solve A x = b for a symmetric positive definite A (m x m, overwritten by its
    Cholesky factor, lower triangle); False when A is not positive definite.
    """
    m = A.shape[0]
    for j in range(m):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, m):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(m):  # L y = b
        s = b[i]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    for i in range(m - 1, -1, -1):  # L^T x = y
        s = x[i]
        for k in range(i + 1, m):
            s -= A[k, i] * x[k]
        x[i] = s / A[i, i]
    return True


@njit(cache=True, nogil=True)
def _gram(jac, free, lam2):
    """A = J_f J_f^T + lam2 I over the free columns of J."""
    m, n = jac.shape
    A = np.empty((m, m))
    for i in range(m):
        for j in range(i + 1):
            s = 0.0
            for k in range(n):
                if free[k]:
                    s += jac[i, k] * jac[j, k]
            A[i, j] = s
            A[j, i] = s
        A[i, i] += lam2
    return A


@njit(cache=True, nogil=True)
def manipulability(jac):
    """sqrt(det(J J^T)) as the product of the Cholesky diagonal; 0 when J J^T is singular."""
    m, n = jac.shape
    A = _gram(jac, np.ones(n, np.bool_), 0.0)
    x = np.zeros(m)
    if not _solve_spd(A, x.copy(), x):
        return 0.0
    p = 1.0
    for i in range(m):
        p *= A[i, i]
    return p


@njit(cache=True, nogil=True)
def _dls(jac, err, lam2, pull, use_pull, free, dq):
    """dq[free] = J_f^T A^-1 (err - J_f pull_f) + pull_f with A = J_f J_f^T + lam2 I, over the
    free joints only (the others' dq is left as it is); without `use_pull`, pull is 0.
    """
    m, n = jac.shape
    A = _gram(jac, free, lam2)
    rhs = np.empty(m)
    for i in range(m):
        s = err[i]
        if use_pull:
            for k in range(n):
                if free[k]:
                    s -= jac[i, k] * pull[k]
        rhs[i] = s
    x = np.empty(m)
    _solve_spd(A, rhs, x)  # lam2 > 0: always positive definite
    for k in range(n):
        if free[k]:
            s = pull[k] if use_pull else 0.0
            for i in range(m):
                s += jac[i, k] * x[i]
            dq[k] = s


@njit(cache=True, nogil=True)
def bounded_step(jac, err0, lam2, lo, hi, dq):
    """The DLS step toward err0 into dq, with every joint that would leave [lo, hi] frozen
    at its bound and the rest solved again; returns whether a bound was hit.
    """
    m, n = jac.shape
    free = np.ones(n, np.bool_)
    _dls(jac, err0, lam2, dq, False, free, dq)
    over = np.zeros(n, np.bool_)
    any_over = False
    for k in range(n):
        if dq[k] < lo[k] or dq[k] > hi[k]:
            over[k] = True
            free[k] = False
            any_over = True
    if not any_over:
        return False
    err = np.empty(m)
    for _ in range(n):
        n_free = 0
        for k in range(n):
            if over[k]:
                dq[k] = min(max(dq[k], lo[k]), hi[k])
            n_free += free[k]
        if n_free == 0:
            break
        for i in range(m):  # what the frozen joints already do is taken off the error
            s = err0[i]
            for k in range(n):
                if not free[k]:
                    s -= jac[i, k] * dq[k]
            err[i] = s
        _dls(jac, err, lam2, dq, False, free, dq)
        any_over = False
        for k in range(n):
            over[k] = free[k] and (dq[k] < lo[k] or dq[k] > hi[k])
            any_over |= over[k]
        if not any_over:
            break
        for k in range(n):
            if over[k]:
                free[k] = False
    for k in range(n):
        dq[k] = min(max(dq[k], lo[k]), hi[k])
    return True


@njit(cache=True, nogil=True)
def streaming_step(jac, err, gain, lam2, q, q_min, q_max, margin, posture, rate, vmax, prev,
                   use_prev, dv, a_brake, dt, q_new, remaining):
    """One streaming IK step (see `robot.ik.ik_step`): the DLS step toward gain x err
    with the null-space pull rate x (posture - q), scaled into the velocity bound vmax [rad
    per tick], blended within dv of the previous step `prev` [rad per tick], then held
    inside the position margins by a velocity damper (decelerating at a_brake [rad/s^2])
    and by freezing joints. Writes q_new (clipped into the limits) and the task error left
    at it (linear prediction), returns whether a bound shortened the step.
    """
    m, n = jac.shape
    lo = np.empty(n)
    hi = np.empty(n)
    pull = np.empty(n)
    for k in range(n):
        lo[k] = min(q_min[k] + margin - q[k], 0.0)  # never push further out if already out
        hi[k] = max(q_max[k] - margin - q[k], 0.0)
        pull[k] = rate * (posture[k] - q[k])
    goal = np.empty(m)
    for i in range(m):
        goal[i] = gain * err[i]
    dq = np.empty(n)
    _dls(jac, goal, lam2, pull, rate > 0.0, np.ones(n, np.bool_), dq)
    limited = False
    ratio = 0.0
    for k in range(n):
        ratio = max(ratio, abs(dq[k]) / max(vmax[k], 1e-15))
    if ratio > 1.0:
        for k in range(n):
            dq[k] /= ratio
        limited = True
    if use_prev:
        worst = 0.0
        for k in range(n):
            worst = max(worst, abs(dq[k] - prev[k]))
        if worst > dv:
            f = dv / worst
            for k in range(n):
                dq[k] = prev[k] + (dq[k] - prev[k]) * f
            limited = True
    outside = False
    for k in range(n):
        hi[k] = min(hi[k], vmax[k], math.sqrt(2.0 * a_brake * hi[k]) * dt)
        lo[k] = max(lo[k], -min(vmax[k], math.sqrt(2.0 * a_brake * -lo[k]) * dt))
        outside |= dq[k] > hi[k] or dq[k] < lo[k]
    if outside:
        # keep what the step achieves in task space with the joints that are free
        achieved = np.empty(m)
        for i in range(m):
            s = 0.0
            for k in range(n):
                s += jac[i, k] * dq[k]
            achieved[i] = s
        bounded_step(jac, achieved, lam2, lo, hi, dq)
        limited = True
    for k in range(n):
        q_new[k] = min(max(q[k] + dq[k], q_min[k]), q_max[k])
    for i in range(m):
        s = err[i]
        for k in range(n):
            s -= jac[i, k] * (q_new[k] - q[k])
        remaining[i] = s
    return limited
