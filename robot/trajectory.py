"""Jerk-limited online trajectories for the 7 arm joints and the gripper (Ruckig).

`JointTrajectory.update(target)` is called once per control period with a
target that may change every tick; it returns the next commanded state.
`stop()` switches to Ruckig's velocity interface with a zero target, which
brakes to rest within the acceleration and jerk limits. Position limits are
not enforced by the community Ruckig (it ignores `max_position`), and a
jerk-limited follower can overshoot a reference that reverses near a limit.
So each update is checked by a safety filter: if a DoF could no longer brake
to rest inside its limits from the new state (`robot.braking`), the tick is
computed again from the previous, safe state with that DoF braking. Braking
from a safe state stays safe, so the positions never leave the limits.

Following a moving reference (`update(target, target_velocity)`), the
`follow_dofs` use Ruckig's velocity interface: the reference's velocity plus
`follow_gain` times the position error. Ruckig's position interface aims at
the reference's state as if it would stay put; a follower a little behind
and a little slower than a fast reference then has no short profile to it,
and the time-optimal one backs off first (measured on a fetch of the
assembly cell: the elbow stalled 12 deg behind a 60 deg/s reference, the TCP
10 cm off its path). The velocity follower stays within 1.3 deg of the same
reference. The correction is capped at sqrt(a_max |error|), the speed that
half the acceleration limit brakes away within the error: a reference that
jumps (a new path started from a moving arm) is caught with a small
overshoot (7 % of a 0.3 rad jump), where a linear law at 20 1/s rang for
seconds at 6 cm. The jerk limit delays the loop: with the reference's
acceleration fed in too, or with a gain from 15 1/s on, it falls into a
limit cycle (+-3.6 deg on a 0.16 m/s circle); 5 1/s keeps a margin of three.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from ruckig import (
    ControlInterface,
    InputParameter,
    OutputParameter,
    Result,
    Ruckig,
    RuckigError,
    Synchronization,
)

from robot.braking import unsafe_axes
from robot.errors import TrajectoryError
from robot.tick_kernels import follow_reference

FOLLOW_GAIN = 5.0  # [1/s] velocity follower: position error -> velocity correction
RESULT_NAMES = {int(v): k for k, v in Result.__members__.items()}


@dataclass(frozen=True)
class TrajectoryLimits:
    """Kinematic limits per degree of freedom (7 joints [rad], then the gripper [m])."""

    v_max: np.ndarray  # [rad/s | m/s]
    a_max: np.ndarray  # [rad/s^2 | m/s^2]
    j_max: np.ndarray  # [rad/s^3 | m/s^3]
    p_min: np.ndarray | None = None  # [rad | m] position limits kept by the safety filter
    p_max: np.ndarray | None = None

    @staticmethod
    def for_arm(
        v_arm: np.ndarray, a_arm: float | np.ndarray = 8.0, j_arm: float | np.ndarray = 80.0,
        v_grip: float = 0.1, a_grip: float = 1.0, j_grip: float = 20.0,
        q_min: np.ndarray | None = None, q_max: np.ndarray | None = None,
        grip_range: tuple[float, float] = (-np.inf, np.inf),
    ) -> TrajectoryLimits:
        """Limits for 7 arm joints (velocity from the URDF) plus one gripper DoF."""
        v = np.append(np.asarray(v_arm, dtype=float), v_grip)
        a = np.append(np.broadcast_to(np.asarray(a_arm, dtype=float), (7,)), a_grip)
        j = np.append(np.broadcast_to(np.asarray(j_arm, dtype=float), (7,)), j_grip)
        lo = None if q_min is None else np.append(q_min, grip_range[0])
        hi = None if q_max is None else np.append(q_max, grip_range[1])
        return TrajectoryLimits(v, a, j, lo, hi)


class TrajectoryState(NamedTuple):
    """Commanded state after one update."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    finished: bool  # at rest on the target (or stopped)


Guard = Callable[[np.ndarray, np.ndarray, np.ndarray], bool]


class JointTrajectory:
    """Online Ruckig generator at a fixed control period.

    Args:
        limits: per-DoF limits; the number of DoF follows from them.
        dt_s: control period [s].
        q0: initial position (at rest).
    """

    LIMIT_BUFFER = 1e-6  # [rad | m] kept inside the position limits against round-off

    def __init__(self, limits: TrajectoryLimits, dt_s: float, q0: np.ndarray,
                 follow_gain: float = FOLLOW_GAIN, follow_dofs: np.ndarray | None = None):
        self.limits = limits
        if not follow_gain > 0:
            raise ValueError(f"follow_gain must be positive [1/s], got {follow_gain}")
        self.follow_gain = float(follow_gain)
        self.dt_s = dt_s
        self.dofs = len(limits.v_max)
        self._otg = Ruckig(self.dofs, dt_s)
        self._inp = InputParameter(self.dofs)
        self._out = OutputParameter(self.dofs)
        inp = self._inp
        inp.max_velocity = limits.v_max.tolist()
        inp.max_acceleration = limits.a_max.tolist()
        inp.max_jerk = limits.j_max.tolist()
        self._position_interface = [ControlInterface.Position] * self.dofs
        self._velocity_interface = [ControlInterface.Velocity] * self.dofs
        follow = np.zeros(self.dofs, bool) if follow_dofs is None else np.asarray(follow_dofs, bool)
        if follow.shape != (self.dofs,):
            raise ValueError(f"follow_dofs needs {self.dofs} entries, got {follow.shape}")
        self._follow = follow
        self._follow_interface = [ControlInterface.Velocity if f else ControlInterface.Position
                                  for f in follow]
        if limits.p_min is not None:  # for the per-tick braking check
            self._brake_limits = (limits.a_max, limits.j_max, limits.p_min + self.LIMIT_BUFFER,
                                  limits.p_max - self.LIMIT_BUFFER)
        # 0.98: keep Ruckig's own validity check (v + a^2 / 2j <= v_max) satisfied
        self._v_cap = 0.98 * limits.v_max
        self._zeros = np.zeros(self.dofs)
        self._v_buf, self._a_buf = np.empty(self.dofs), np.empty(self.dofs)  # reused
        self._unsafe = np.zeros(self.dofs, bool)
        self._all = np.ones(self.dofs, bool)
        self.guarded = False  # the last update's guard made every DoF brake
        self.filter_interventions = 0  # ticks on which the safety filter made a DoF brake
        self.feedforward_fallbacks = 0  # ticks followed without the acceleration feed-forward
        self.reset(q0)

    def reset(self, q: np.ndarray) -> None:
        """Put the generator at rest at `q` (e.g. after teleporting the robot)."""
        zeros = [0.0] * self.dofs
        inp = self._inp
        inp.current_position = np.asarray(q, dtype=float).tolist()
        inp.current_velocity = zeros
        inp.current_acceleration = zeros
        inp.target_position = inp.current_position
        inp.target_velocity = zeros
        inp.target_acceleration = zeros
        inp.control_interface = ControlInterface.Position
        inp.per_dof_control_interface = self._position_interface
        self.stopping = False

    @property
    def position(self) -> np.ndarray:
        """Current commanded position."""
        return np.array(self._inp.current_position)

    @property
    def velocity(self) -> np.ndarray:
        """Current commanded velocity."""
        return np.array(self._inp.current_velocity)

    @property
    def acceleration(self) -> np.ndarray:
        """Current commanded acceleration."""
        return np.array(self._inp.current_acceleration)

    def update(
        self, target: np.ndarray | None = None, target_velocity: np.ndarray | None = None,
        target_acceleration: np.ndarray | None = None, guard: Guard | None = None,
    ) -> TrajectoryState:
        """Advance one control period toward `target` (None: keep the last target or stop).

        Without `target_velocity` this is a point-to-point move to rest, all DoF
        time-synchronized. With it (and `target_acceleration`, default zero) the
        generator follows a moving reference, each DoF on its own: the
        `follow_dofs` by velocity (reference velocity + gain x position error,
        see the module docstring), the others toward the reference's state
        (with `target_acceleration` as its acceleration). Without the
        reference's velocity Ruckig would plan to stop at every sample and lag
        behind. Velocities and accelerations are clipped to the limits.

        `guard(position, velocity, acceleration)` judges the new state (after the
        joint-limit filter): if it returns False, the tick is redone with every DoF
        braking from the current state, `guarded` says so, and the caller calls `stop()`
        to go on braking. Braking from a state the guard accepted last tick is what the
        guard vouched for (the collision brake, `robot.collision.BrakeGuard`).

        Raises:
            TrajectoryError: Ruckig returned an error code (named in the message).
        """
        inp = self._inp
        self.guarded = False
        if target is None and not self.stopping and \
                inp.per_dof_control_interface == self._follow_interface and self._follow.any():
            # no new reference for a velocity follower: brake, do not coast on at its speed
            inp.target_velocity = np.where(self._follow, 0.0, inp.target_velocity).tolist()
        if target is not None:
            if self.stopping:
                inp.control_interface = ControlInterface.Position
                self.stopping = False
            inp.target_position = target.tolist()
            lim = self.limits
            if target_velocity is None:
                inp.target_velocity = [0.0] * self.dofs
                inp.target_acceleration = [0.0] * self.dofs
                inp.synchronization = Synchronization.Time
                inp.per_dof_control_interface = self._position_interface
            else:
                acc = self._zeros if target_acceleration is None else target_acceleration
                v, a = self._v_buf, self._a_buf
                follow_reference(np.asarray(target, dtype=float),
                                 np.asarray(target_velocity, dtype=float),
                                 np.asarray(acc, dtype=float), np.array(inp.current_position),
                                 self._follow, self.follow_gain, lim.a_max, lim.j_max,
                                 self._v_cap, v, a)
                inp.target_velocity = v.tolist()
                inp.target_acceleration = a.tolist()
                inp.synchronization = Synchronization.No
                inp.per_dof_control_interface = self._follow_interface
        try:
            result = self._otg.update(inp, self._out)
        except RuckigError:
            # Velocity residue of ~1e-16 with the target at the current position makes
            # Ruckig's profile search fail; snap such residue to zero and try once more.
            self._snap_residue()
            try:
                result = self._otg.update(inp, self._out)
            except RuckigError as exc:  # input validation raises instead of returning -100
                if not any(inp.target_acceleration):
                    code = int(Result.ErrorInvalidInput)
                    raise TrajectoryError(code, RESULT_NAMES[code], str(exc).strip()) from exc
                # a target "almost at rest but accelerating" (a smoothed feed-forward) can
                # have no profile: follow with the reference's velocity only this tick
                inp.target_acceleration = [0.0] * self.dofs
                self.feedforward_fallbacks += 1
                try:
                    result = self._otg.update(inp, self._out)
                except RuckigError as exc2:
                    code = int(Result.ErrorInvalidInput)
                    raise TrajectoryError(code, RESULT_NAMES[code], str(exc2).strip()) from exc2
        code = int(result)
        if code < 0:
            raise TrajectoryError(code, RESULT_NAMES.get(code, "unknown"), f"target={target}")
        pos, vel, acc = self._new_state()
        if self.limits.p_min is not None and not self.stopping:
            unsafe = self._unsafe
            if unsafe_axes(pos, vel, acc, *self._brake_limits, unsafe):
                code = self._brake(unsafe)
                pos, vel, acc = self._new_state()
        if guard is not None and not self.stopping and not guard(pos, vel, acc):
            self.guarded = True
            code = self._brake(self._all)
            pos, vel, acc = self._new_state()
        self._out.pass_to_input(inp)
        return TrajectoryState(pos, vel, acc, code == int(Result.Finished))

    def _new_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        out = self._out
        return np.array(out.new_position), np.array(out.new_velocity), \
            np.array(out.new_acceleration)

    def _brake(self, unsafe: np.ndarray) -> int:
        """Redo this tick with braking on every DoF that could not stop inside its limits."""
        out = self._out
        self.filter_interventions += 1
        inp = self._inp
        saved = (inp.target_velocity, inp.target_acceleration, inp.synchronization)
        interfaces = list(inp.per_dof_control_interface or self._position_interface)
        inp.per_dof_control_interface = [
            ControlInterface.Velocity if u else c for u, c in zip(unsafe, interfaces)
        ]
        vel = np.where(unsafe, 0.0, saved[0])
        acc = np.where(unsafe, 0.0, saved[1])
        inp.target_velocity, inp.target_acceleration = vel.tolist(), acc.tolist()
        inp.synchronization = Synchronization.No
        try:
            code = int(self._otg.update(inp, out))
        finally:
            inp.per_dof_control_interface = interfaces
            inp.target_velocity, inp.target_acceleration, inp.synchronization = saved
        if code < 0:
            raise TrajectoryError(code, RESULT_NAMES.get(code, "unknown"), "while braking")
        return code

    def _snap_residue(self, tol: float = 1e-12) -> None:
        inp = self._inp
        for name in ("current_velocity", "current_acceleration"):
            values = np.array(getattr(inp, name))
            values[np.abs(values) < tol] = 0.0
            setattr(inp, name, values.tolist())

    def stop(self) -> None:
        """Brake to rest within the acceleration and jerk limits from the next update on."""
        inp = self._inp
        inp.control_interface = ControlInterface.Velocity
        inp.per_dof_control_interface = self._velocity_interface
        zeros = [0.0] * self.dofs
        inp.target_velocity = zeros
        inp.target_acceleration = zeros
        # each axis brakes on its own, as robot.braking's rest positions assume (a time-
        # synchronised brake after a far move would stretch the faster axes' paths)
        inp.synchronization = Synchronization.No
        self.stopping = True

    def at_rest(self, tol: float = 1e-9) -> bool:
        """Whether the commanded velocity and acceleration are (numerically) zero."""
        inp = self._inp
        return bool(
            np.abs(inp.current_velocity).max() <= tol and np.abs(inp.current_acceleration).max() <= tol
        )
