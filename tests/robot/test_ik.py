"""IK: convergence, statuses, limits, singularities, and a finite-difference Jacobian."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robot.errors import InvalidTarget
from robot.ik import (
    LWA,
    IkConfig,
    IkStatus,
    ik_step,
    pose_from,
    solve_ik,
    solve_ik_far,
)


def test_pinocchio_jacobian_matches_finite_differences(arm):
    """The Jacobian the IK uses equals the finite difference of the FK (independent truth)."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = arm.random_q(rng)
        J = pin.computeFrameJacobian(arm.model, arm.data, q, arm.tcp_id, LWA)
        T0 = arm.fk(q)
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = 1e-7
            T1 = arm.fk(q + dq)
            lin = (T1.translation - T0.translation) / 1e-7
            ang = T0.rotation @ pin.log3(T0.rotation.T @ T1.rotation) / 1e-7
            np.testing.assert_allclose(J[:3, i], lin, atol=1e-5)
            np.testing.assert_allclose(J[3:, i], ang, atol=1e-5)


def test_step_is_zero_when_task_is_already_fulfilled(arm):
    q = arm.q_home()
    res = ik_step(arm, q, arm.fk(q), IkConfig(posture_rate=0.0), dt_s=1e-3)
    assert res.status is IkStatus.CONVERGED
    np.testing.assert_allclose(res.q, q, atol=1e-12)


def test_solve_converges_on_reachable_targets_within_limits(arm):
    rng = np.random.default_rng(11)
    for _ in range(100):
        q_true = arm.random_q(rng, np.radians(5))
        q0 = arm.clip(q_true + rng.normal(scale=0.05, size=7), np.radians(2))
        target = arm.fk(q_true)
        res = solve_ik(arm, q0, target)
        assert res.status is IkStatus.CONVERGED
        reached = arm.fk(res.q)
        # checked against the FK, not against the solver's own error report
        assert np.linalg.norm(reached.translation - target.translation) < 1e-4
        assert np.linalg.norm(pin.log3(reached.rotation.T @ target.rotation)) < np.radians(0.1)
        assert np.all(res.q >= arm.limits.q_min) and np.all(res.q <= arm.limits.q_max)


def test_far_solve_converges_from_random_starts(arm):
    rng = np.random.default_rng(5)
    ok = 0
    for _ in range(100):
        target = arm.fk(arm.random_q(rng, np.radians(3)))
        res = solve_ik_far(arm, arm.random_q(rng), target, rng=rng)
        ok += res.status is IkStatus.CONVERGED
        assert np.all(np.isfinite(res.q))
        assert np.all(res.q >= arm.limits.q_min) and np.all(res.q <= arm.limits.q_max)
    assert ok >= 99


def test_unreachable_target_is_reported_and_q_stays_finite(arm):
    far = pin.SE3(np.eye(3), np.array([2.5, 0.0, 0.5]))
    res = solve_ik_far(arm, arm.q_home(), far)
    assert res.status is IkStatus.UNREACHABLE and np.all(np.isfinite(res.q))
    step = ik_step(arm, arm.q_home(), far, dt_s=1e-3)
    assert step.status is IkStatus.UNREACHABLE and np.all(np.isfinite(step.q))


def test_position_only_ignores_orientation(arm):
    q = arm.q_home()
    T = arm.fk(q)
    target = pin.SE3(pin.exp3(np.array([0.0, 0.0, 2.0])) @ T.rotation, T.translation + 0.02)
    res = solve_ik(arm, q, target, IkConfig(rot_weight=0.0))
    assert res.status is IkStatus.CONVERGED
    assert np.linalg.norm(arm.fk(res.q).translation - target.translation) < 1e-4


def test_step_respects_velocity_and_position_limits(arm):
    """A far target: each step moves at most v_max * dt and never past the margin."""
    cfg = IkConfig()
    q = arm.q_home()
    q[3] = arm.limits.q_min[3] + cfg.limit_margin + 0.01  # elbow near its bound
    target = pin.SE3(np.eye(3), np.array([0.1, 0.2, 0.3]))
    dt = 1e-3
    for _ in range(2000):
        res = ik_step(arm, q, target, cfg, dt_s=dt)
        assert np.all(np.abs(res.q - q) <= arm.limits.v_max * dt + 1e-12)
        assert np.all(res.q >= arm.limits.q_min + cfg.limit_margin - 1e-12)
        assert np.all(res.q <= arm.limits.q_max - cfg.limit_margin + 1e-12)
        q = res.q


def test_singular_configuration_is_damped_not_exploded(arm):
    """Stretched arm (q = 0): a lateral target gives a bounded, finite step and says so."""
    q = np.zeros(7)
    T = arm.fk(q)
    target = pin.SE3(T.rotation, T.translation + np.array([0.0, 0.0, 0.05]))  # beyond reach
    res = ik_step(arm, q, target, IkConfig(), dt_s=1e-3)
    assert res.manipulability < IkConfig().manip_threshold
    assert res.status in (IkStatus.NEAR_SINGULARITY, IkStatus.UNREACHABLE)
    assert np.all(np.isfinite(res.q)) and np.max(np.abs(res.q - q)) < 0.01


@pytest.mark.parametrize(
    "p, quat, why",
    [
        ([0.5, 0.0], [0, 0, 0, 1], "shape"),
        ([0.5, np.nan, 0.3], [0, 0, 0, 1], "NaN"),
        ([0.5, 0.0, np.inf], [0, 0, 0, 1], "NaN or inf"),
        ([0.5, 0.0, 0.3], [0, 0, 0, 2], "norm"),
        ([0.5, 0.0, 0.3], [0, 0, 1], "shape"),
    ],
)
def test_bad_targets_raise_a_clear_error(p, quat, why):
    with pytest.raises(InvalidTarget, match=why):
        pose_from(p, quat)


def test_compiled_solves_agree_with_lapack():
    """The IK kernels' 6x6 Cholesky against numpy's LAPACK: manipulability sqrt(det(J J^T))
    (0 for a rank-deficient J), the damped least-squares step, and the bounded step's fixed
    point: every joint inside its bounds, the frozen ones at a bound, and the free ones the
    damped least-squares solution of the error the frozen ones leave."""
    from robot import ik_kernels as k

    rng = np.random.default_rng(5)
    lam2 = 1e-3
    for trial in range(200):
        m = 6 if trial % 2 else 3
        J = rng.normal(size=(m, 7))
        if trial % 10 == 0:
            J[1] = J[0]  # rank-deficient
        expected = np.sqrt(max(np.linalg.det(J @ J.T), 0.0))
        assert k.manipulability(J) == pytest.approx(expected, rel=1e-9, abs=1e-6)
        e = rng.normal(size=m)
        wide = np.full(7, 1e9)
        dq = np.empty(7)
        assert not k.bounded_step(J, e, lam2, -wide, wide, dq)
        np.testing.assert_allclose(dq, J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(m), e),
                                   rtol=1e-9, atol=1e-12)
        lo, hi = -rng.uniform(0.0, 0.3, 7), rng.uniform(0.0, 0.3, 7)
        hit = k.bounded_step(J, 3 * e, lam2, lo, hi, dq)
        assert np.all(dq >= lo) and np.all(dq <= hi)
        frozen = (dq == lo) | (dq == hi)
        assert hit or not frozen.any()
        f = ~frozen
        if f.any():
            Jf = J[:, f]
            rest = 3 * e - J[:, frozen] @ dq[frozen]
            free_dq = Jf.T @ np.linalg.solve(Jf @ Jf.T + lam2 * np.eye(m), rest)
            inside = (free_dq > lo[f]) & (free_dq < hi[f])
            np.testing.assert_allclose(dq[f][inside], free_dq[inside], rtol=1e-8, atol=1e-10)
