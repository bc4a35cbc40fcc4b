"""The closed-form stop position equals Ruckig's own braking trajectory (independent truth)."""

from __future__ import annotations

import numpy as np
from ruckig import ControlInterface, InputParameter, Ruckig, Trajectory

from robot.braking import rest_reach, stop_position, unsafe_axes


def _ruckig_rest(v: float, a: float, a_max: float, j_max: float) -> float:
    """Where Ruckig's own velocity-interface braking from (0, v, a) comes to rest."""
    inp = InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [v], [a]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [100.0], [a_max], [j_max]
    inp.control_interface = ControlInterface.Velocity
    inp.target_velocity, inp.target_acceleration = [0.0], [0.0]
    traj = Trajectory(1)
    Ruckig(1).calculate(inp, traj)
    return traj.at_time(traj.duration)[0][0]


def test_stop_position_matches_ruckig_velocity_interface_braking():
    rng = np.random.default_rng(0)
    for _ in range(2000):
        A, J = rng.uniform(1, 10), rng.uniform(5, 200)
        v, a = rng.uniform(-2, 2), rng.uniform(-A, A)
        expected = _ruckig_rest(v, a, A, J)
        ours = stop_position(np.zeros(1), np.array([v]), np.array([a]), np.array([A]), np.array([J]))
        assert abs(ours[0] - expected) < 1e-9


def test_the_cheap_reach_bounds_the_travel_of_ruckigs_braking():
    """rest_reach (the per-tick screen) is never less than how far Ruckig's own braking
    trajectory goes, including at rest, at the acceleration limit and at tiny speeds."""
    rng = np.random.default_rng(2)
    for k in range(2000):
        A, J = rng.uniform(0.5, 20), rng.uniform(2, 500)
        v = (rng.uniform(-3, 3), 0.0, 1e-9, -1e-6)[k % 4]
        a = (rng.uniform(-A, A), A, -A, 0.0)[(k // 4) % 4]
        travel = abs(_ruckig_rest(v, a, A, J))
        assert travel <= rest_reach(v, a, A, J) + 1e-12, (v, a, A, J)


def test_the_per_tick_check_flags_exactly_the_axes_whose_braking_leaves_the_limits():
    """unsafe_axes (used every tick) agrees with Ruckig's braking: an axis is
    flagged iff its rest position is past a limit."""
    rng = np.random.default_rng(1)
    for _ in range(300):
        n = 8
        A, J = rng.uniform(1, 10, n), rng.uniform(5, 200, n)
        v, a = rng.uniform(-2, 2, n), rng.uniform(-A, A)
        rest = np.array([_ruckig_rest(v[i], a[i], A[i], J[i]) for i in range(n)])
        lo, hi = rng.uniform(-0.5, 0.0, n), rng.uniform(0.0, 0.5, n)
        expected = np.nonzero((rest > hi + 1e-9) | (rest < lo - 1e-9))[0].tolist()
        borderline = np.nonzero((np.abs(rest - hi) < 1e-9) | (np.abs(rest - lo) < 1e-9))[0]
        unsafe = np.zeros(n, bool)
        count = unsafe_axes(np.zeros(n), v, a, A, J, lo, hi, unsafe)
        got = np.flatnonzero(unsafe).tolist()
        assert count == len(got)
        assert [i for i in got if i not in borderline] == expected
