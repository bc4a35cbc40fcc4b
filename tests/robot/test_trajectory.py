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


def _min_jerk_ref(d, T, t):
    """Position, velocity and acceleration of a minimum-jerk move of d in T at time t."""
    s = np.clip(t / T, 0.0, 1.0)
    return (d * s**3 * (10 - 15 * s + 6 * s * s), d / T * 30 * s * s * (1 - s) ** 2,
            d / T**2 * 60 * s * (1 - s) * (1 - 2 * s) * (t < T))


def test_velocity_follower_keeps_up_with_a_fast_reference_within_limits():
    """A move asking 90 % of the speed limit at its peak: the velocity follower stays close to
    the analytic reference all the way and ends on it, inside every limit."""
    lim = TrajectoryLimits(np.array([1.3]), np.array([8.0]), np.array([80.0]))
    d, T = 1.0, 1.875 * 1.0 / (0.9 * 1.3)  # peak speed 1.875 d / T = 0.9 v_max
    tr = JointTrajectory(lim, DT, np.zeros(1), follow_dofs=np.array([True]))
    states, errors = [], []
    for k in range(1, int((T + 1.0) / DT)):
        p, v, a = _min_jerk_ref(d, T, k * DT)
        s = tr.update(np.array([p]), np.array([v]), np.array([a]))
        states.append(s)
        errors.append(abs(s.position[0] - p))
    _check_limits(states, lim)
    assert max(errors) < 0.02  # rad
    assert abs(states[-1].position[0] - d) < 1e-4 and abs(states[-1].velocity[0]) < 1e-3


def test_velocity_follower_catches_a_jumping_reference_without_ringing():
    """A reference that jumps 0.3 rad and stays: reached with one small overshoot, then
    settled (a jerk-limited loop with too much gain would swing around it)."""
    lim = TrajectoryLimits(np.array([1.3]), np.array([8.0]), np.array([80.0]))
    tr = JointTrajectory(lim, DT, np.zeros(1), follow_dofs=np.array([True]))
    pos = np.array([tr.update(np.array([0.3]), np.zeros(1)).position[0] for _ in range(4000)])
    assert pos.max() <= 0.3 * 1.10
    crossings = np.count_nonzero(np.diff(np.sign(pos - 0.3)) != 0)
    assert crossings <= 2
    assert abs(pos[-1] - 0.3) < 1e-4


def test_velocity_follower_without_a_new_reference_brakes():
    lim = TrajectoryLimits(np.array([1.3]), np.array([8.0]), np.array([80.0]))
    tr = JointTrajectory(lim, DT, np.zeros(1), follow_dofs=np.array([True]))
    for k in range(300):  # moving at 0.5 rad/s
        tr.update(np.array([0.5 * k * DT]), np.array([0.5]))
    assert tr.velocity[0] > 0.3
    states = [tr.update() for _ in range(1000)]
    assert abs(states[-1].velocity[0]) < 1e-6  # stopped instead of coasting on
    _check_limits(states, lim)


def test_follow_settings_are_checked():
    lim = TrajectoryLimits(np.array([1.0, 1.0]), np.array([5.0, 5.0]), np.array([50.0, 50.0]))
    with pytest.raises(ValueError, match="follow_gain"):
        JointTrajectory(lim, DT, np.zeros(2), follow_gain=0.0)
    with pytest.raises(ValueError, match="follow_dofs"):
        JointTrajectory(lim, DT, np.zeros(2), follow_dofs=np.array([True]))
