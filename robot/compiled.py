"""Compile the control tick's numba kernels before they are first needed.

The IK step, the trajectory's follower and braking check, the reference update and
the arm-to-hand distance are numba kernels (~12 s to compile on this 2-core
machine). numba keeps the machine code in `robot/__pycache__` and
`bridge/__pycache__` (`cache=True`), so every later process loads it in
milliseconds; `gesturearm models` (the first step of `make test`) calls
`compile_kernels`, so that the test workers and the nodes they start find the cache
filled instead of each compiling the same code.
"""

from __future__ import annotations

import time


def compile_kernels() -> float:
    """Stream a target to a controller near a joint bound and solve one IK, which calls
    every kernel with the argument types of live use (a cache hit when compiled before).
    Returns the seconds it took.
    """
    import numpy as np
    import pinocchio as pin

    from bridge.geometry import polyline_distance
    from robot.controller import Controller
    from robot.ik import solve_ik
    from robot.model import ArmModel

    t0 = time.perf_counter()
    arm = ArmModel()
    q0 = arm.q_home()
    ctl = Controller(arm, q0)
    goal = arm.fk(q0)
    quat = pin.Quaternion(goal.rotation)
    far = goal.translation + np.array([0.3, 0.0, 0.0])  # beyond the arm's margins
    for k in range(20):
        ctl.set_target(far, [quat.x, quat.y, quat.z, quat.w], k * 1_000_000)
        ctl.step(k * 1_000_000)
    solve_ik(arm, q0, pin.SE3(goal.rotation, far))
    polyline_distance(far, np.array([goal.translation, far + 0.1]))
    return time.perf_counter() - t0
