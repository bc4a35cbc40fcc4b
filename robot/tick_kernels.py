"""Compiled (numba) per-joint arithmetic of the control tick outside the IK step.

Each kernel is one loop over the joints in place of ~10 numpy expressions on 7- or
8-vectors, where every numpy call costs more than its arithmetic. `JointTrajectory.update`
and `Controller` document what they compute. A kernel here calls only kernels of this
file (numba re-validates a cached kernel against its own file only).
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, nogil=True)
def follow_reference(target, v_ref, a_ref, current, follow, gain, a_max, j_max, v_cap,
                     v_out, a_out):
    """Ruckig's target velocity and acceleration for following a moving reference.

    A `follow` DoF (velocity interface) gets the reference's velocity plus the correction
    gain x error, capped at sqrt(a_max |error|) (the speed half the acceleration limit
    brakes away within the error), and no target acceleration. Every velocity is clipped
    to +-v_cap; the other DoFs keep the reference's acceleration, clipped to what
    sqrt(2 j_max (v_cap - |v|)) allows, so Ruckig's own validity check holds.
    """
    for i in range(target.shape[0]):
        v = v_ref[i]
        if follow[i]:
            e = target[i] - current[i]
            v += math.copysign(min(gain * abs(e), math.sqrt(a_max[i] * abs(e))), e)
        v = min(max(v, -v_cap[i]), v_cap[i])
        v_out[i] = v
        if follow[i]:
            a_out[i] = 0.0
        else:
            a_ok = min(a_max[i], math.sqrt(2.0 * j_max[i] * (v_cap[i] - abs(v))))
            a_out[i] = min(max(a_ref[i], -a_ok), a_ok)


@njit(cache=True, nogil=True)
def next_reference(q_new, q_ref, dq_ref, ddq_ref, dt, blend, q_lo, q_hi, dq_out, ddq_out):
    """The joint reference's velocity and acceleration after a step to q_new.

    dq_out = (q_new - q_ref) / dt; the acceleration (dq_out - dq_ref) / dt low-passed
    with weight `blend` on the new value (1: raw), and 0 on every joint whose reference
    stopped (|dq| < 1e-9). Returns whether q_new is within the band [q_lo, q_hi] of any
    joint's bound (at or below q_lo, at or above q_hi).
    """
    at_bound = False
    for k in range(q_new.shape[0]):
        dq = (q_new[k] - q_ref[k]) / dt
        dd = (dq - dq_ref[k]) / dt
        dd = ddq_ref[k] + blend * (dd - ddq_ref[k]) if blend < 1.0 else dd
        ddq_out[k] = 0.0 if abs(dq) < 1e-9 else dd
        dq_out[k] = dq
        at_bound |= q_new[k] <= q_lo[k] or q_new[k] >= q_hi[k]
    return at_bound
