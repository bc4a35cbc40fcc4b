"""Ruckig trajectories: limits hold, stop() brakes to rest, error codes are named."""

from __future__ import annotations

import numpy as np
import pytest

from robot.errors import TrajectoryError
from robot.trajectory import JointTrajectory, TrajectoryLimits

DT = 1e-3


def _check_limits(states, lim, dt=DT):
    pos = np.array([s.position for s in states])
    vel = np.array([s.velocity for s in states])
    acc = np.array([s.acceleration for s in states])
    assert np.all(np.abs(vel) <= lim.v_max * (1 + 1e-9) + 1e-12)
    assert np.all(np.abs(acc) <= lim.a_max * (1 + 1e-9) + 1e-12)
    jerk = np.diff(acc, axis=0) / dt  # finite differences: independent of Ruckig's report
    assert np.all(np.abs(jerk) <= lim.j_max * (1 + 1e-6) + 1e-9)
    # position is the integral of velocity (trapezoid), to within the jerk term
    np.testing.assert_allclose(np.diff(pos, axis=0), (vel[1:] + vel[:-1]) / 2 * dt, atol=1e-6)


def test_point_to_point_reaches_target_at_rest_within_limits():
    lim = TrajectoryLimits(np.array([1.0, 2.0]), np.array([5.0, 5.0]), np.array([50.0, 50.0]))
    tr = JointTrajectory(lim, DT, np.zeros(2))
    states = []
    for _ in range(5000):
        s = tr.update(np.array([1.0, -0.5]))
        states.append(s)
        if s.finished:
            break
    assert states[-1].finished
    np.testing.assert_allclose(states[-1].position, [1.0, -0.5], atol=1e-9)
    _check_limits(states, lim)


def test_changing_target_every_tick_never_breaks_limits_or_passes_the_targets():
    rng = np.random.default_rng(2)
    lim = TrajectoryLimits.for_arm(np.full(7, 1.5))
    tr = JointTrajectory(lim, DT, np.zeros(8))
    states, targets = [], []
    target = np.zeros(8)
    for k in range(20000):
        if k % 33 == 0:
            target = np.clip(target + rng.normal(scale=0.2, size=8), -1.0, 1.0)
        targets.append(target)
        states.append(tr.update(target))
    _check_limits(states, lim)
    pos = np.array([s.position for s in states])
    tg = np.array(targets)
    assert np.all(pos <= tg.max(axis=0) + 1e-9) and np.all(pos >= tg.min(axis=0) - 1e-9)


def test_stop_brakes_to_rest_within_limits():
    lim = TrajectoryLimits.for_arm(np.full(7, 1.5))
    tr = JointTrajectory(lim, DT, np.zeros(8))
    goal = np.append(np.full(7, 2.0), 0.03)  # the gripper DoF moves only 3 cm
    states = [tr.update(goal) for _ in range(300)]  # moving fast
    assert np.abs(states[-1].velocity).max() > 0.5
    tr.stop()
    for _ in range(2000):
        states.append(tr.update())
        if tr.at_rest():
            break
    assert tr.at_rest()
    _check_limits(states, lim)
    assert np.all(states[-1].position[:7] < 2.0)  # stopped short of the old target


def test_ruckig_errors_become_trajectory_error_naming_the_code():
    lim = TrajectoryLimits(np.array([1.0]), np.array([5.0]), np.array([50.0]))
    tr = JointTrajectory(lim, DT, np.zeros(1))
    with pytest.raises(TrajectoryError, match=r"-100 \(ErrorInvalidInput\)"):
        tr.update(np.array([np.nan]))
