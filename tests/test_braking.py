"""The closed-form stop position equals Ruckig's own braking trajectory (independent truth)."""

from __future__ import annotations

import numpy as np
from ruckig import ControlInterface, InputParameter, Ruckig, Trajectory

from robot.braking import stop_position


def test_stop_position_matches_ruckig_velocity_interface_braking():
    rng = np.random.default_rng(0)
    for _ in range(2000):
        A, J = rng.uniform(1, 10), rng.uniform(5, 200)
        v, a = rng.uniform(-2, 2), rng.uniform(-A, A)
        inp = InputParameter(1)
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [v], [a]
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [100.0], [A], [J]
        inp.control_interface = ControlInterface.Velocity
        inp.target_velocity, inp.target_acceleration = [0.0], [0.0]
        traj = Trajectory(1)
        Ruckig(1).calculate(inp, traj)
        expected = traj.at_time(traj.duration)[0][0]
        ours = stop_position(np.zeros(1), np.array([v]), np.array([a]), np.array([A]), np.array([J]))
        assert abs(ours[0] - expected) < 1e-9
