"""The control tick's compiled per-joint arithmetic against the formulas it stands for."""

from __future__ import annotations

import numpy as np

from robot.tick_kernels import follow_reference, next_reference


def test_next_reference_is_the_finite_difference_low_passed_and_flags_bounds():
    rng = np.random.default_rng(1)
    q_ref, dq_ref, ddq_ref = rng.normal(0, 1, 7), rng.normal(0, 1, 7), rng.normal(0, 1, 7)
    q_new = q_ref + rng.normal(0, 1e-3, 7)
    q_new[3] = q_ref[3]  # a joint that stopped
    dq, ddq = np.empty(7), np.empty(7)
    lo, hi = np.full(7, -5.0), np.full(7, 5.0)
    assert not next_reference(q_new, q_ref, dq_ref, ddq_ref, 1e-3, 0.3, lo, hi, dq, ddq)
    want_dq = (q_new - q_ref) / 1e-3
    want_dd = ddq_ref + 0.3 * ((want_dq - dq_ref) / 1e-3 - ddq_ref)
    want_dd[3] = 0.0
    np.testing.assert_allclose(dq, want_dq, rtol=1e-12)
    np.testing.assert_allclose(ddq, want_dd, rtol=1e-12)
    hi[5] = q_new[5]
    assert next_reference(q_new, q_ref, dq_ref, ddq_ref, 1e-3, 0.3, lo, hi, dq, ddq)


def test_following_caps_the_correction_by_the_braking_speed_and_every_velocity():
    target, current = np.array([1.0, 0.0]), np.array([0.0, 0.0])
    v_ref, a_ref = np.array([0.1, 0.5]), np.array([0.0, 3.0])
    a_max, j_max, v_cap = np.array([4.0, 4.0]), np.array([100.0, 100.0]), np.array([1.5, 1.5])
    v, a = np.empty(2), np.empty(2)
    follow_reference(target, v_ref, a_ref, current, np.array([True, False]), 10.0, a_max, j_max, v_cap, v, a)
    assert v[0] == min(0.1 + min(10.0, np.sqrt(4.0)), 1.5) and a[0] == 0.0  # sqrt(a_max e) = 2 caps 10 e
    assert v[1] == 0.5 and a[1] == min(3.0, np.sqrt(2 * 100.0 * (1.5 - 0.5)))
