"""The arm controller: pose targets at any rate in, jerk-limited joint commands out.

Each control tick (`step`) runs: stale check → workspace clamp → one bounded
IK step of a joint reference `q_ref` toward the target (speed scaled near
singularities and by the external safety scale) → Ruckig toward `q_ref`.
A bad target is rejected with `InvalidTarget` and counted; the arm keeps its
last safe target. Far moves (`move_to`) use the full IK solve and a
point-to-point Ruckig move.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from enum import Enum
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from robot.collision import BrakeGuard, CollisionConfig, CollisionModel, ReferenceDamper
from robot.errors import InvalidTarget
from robot.ik import IkConfig, IkStatus, check_pose, ik_step, pose_from, solve_ik_far
from robot.model import ArmModel
from robot.safety import SafetyConfig, Status
from robot.tick_kernels import next_reference
from robot.trajectory import JointTrajectory, TrajectoryLimits


class Mode(Enum):
    """What the controller is doing."""

    HOLD = "hold"  # at rest or braking to rest
    SERVO = "servo"  # following streamed pose targets
    MOVE = "move"  # point-to-point joint move to a solved goal


@dataclass
class ControllerConfig:
    """Settings of the controller."""

    dt_s: float = 1e-3  # control period [s]
    a_max: float = 8.0  # joint acceleration limit [rad/s^2]
    j_max: float = 80.0  # joint jerk limit [rad/s^3]
    servo_gain: float = 60.0  # [1/s] fraction of the pose error removed per second
    ff_accel_tau_s: float = 0.06  # [s] low-pass of the acceleration fed forward to Ruckig
    ik: IkConfig = field(default_factory=IkConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    collision: CollisionConfig = field(default_factory=CollisionConfig)
    gripper_open: float = 0.03  # [m] per finger
    # follow the IK reference by velocity (robot.trajectory): for smooth planned paths, where
    # Ruckig's state follower stalls behind fast joints; a noisy camera-rate stream is
    # smoothed better by the state follower (5 mm target noise: 20 -> 25 mm TCP RMS)
    follow_velocity: bool = False


class Tick(NamedTuple):
    """What one control tick commands."""

    q: np.ndarray  # [rad] commanded joint positions
    dq: np.ndarray  # [rad/s]
    ddq: np.ndarray  # [rad/s^2]
    finger: float  # [m] commanded finger position (each finger)
    status: Status
    mode: Mode
    target_stamp_ns: int  # stamp of the target this tick used (0: none)


class Controller:
    """Streams IK + Ruckig at the control period; see the module docstring.

    Args:
        arm: the kinematic model.
        q0: initial joint positions [rad] (the arm is at rest there).
        config: settings.
    """

    BACKOFF_RAD_S = 0.1  # [rad/s] the fastest joint's speed backing away after a collision stop
    BACKOFF_TICKS = 3000  # a collision stop not cleared by then ends in hold

    def __init__(self, arm: ArmModel, q0: np.ndarray, config: ControllerConfig | None = None):
        self.arm = arm
        self.config = cfg = config or ControllerConfig()
        limits = TrajectoryLimits.for_arm(
            arm.limits.v_max, cfg.a_max, cfg.j_max, q_min=arm.limits.q_min,
            q_max=arm.limits.q_max, grip_range=(-1e-3, arm.finger_travel + 1e-3),
        )
        # with follow_velocity the joints follow the IK reference by velocity; the gripper
        # always goes to its target
        self.traj = JointTrajectory(limits, cfg.dt_s, np.append(q0, cfg.gripper_open),
                                    follow_dofs=(np.arange(8) < 7) & cfg.follow_velocity)
        self.q_ref = np.array(q0, dtype=float)
        self.dq_ref = np.zeros(arm.nq)  # [rad/s] velocity of the reference, fed to Ruckig
        self.ddq_ref = np.zeros(arm.nq)  # [rad/s^2] its acceleration, fed to Ruckig
        self.finger_target = cfg.gripper_open
        self.mode = Mode.HOLD
        self.target: pin.SE3 | None = None
        self.target_stamp_ns = 0
        self.speed_scale = 1.0
        self.rejected: Counter[str] = Counter()
        self.status_counts: Counter[Status] = Counter()
        self._manip_prev = np.inf
        self._move_goal: np.ndarray | None = None
        self._target_from: pin.SE3 | None = None
        self._target_period_ns = 0
        self._target_turn = np.zeros(3)  # log3 of the rotation from _target_from to target
        # the 8-DoF reference handed to Ruckig each tick (7 joints + gripper), reused
        self._ref8 = np.zeros((3, 8))
        # two guards on one collision model: the IK reference's next step, and where the
        # commanded arm would come to rest if it braked now (the follower's joint path is
        # not the reference's: at speed the two part by several centimetres)
        self.collision: ReferenceDamper | None = None
        self._brake_guard: BrakeGuard | None = None
        self._guard = None  # the brake guard as the trajectory's guard
        self._collision_braking = False
        self._backing_off = False  # after a collision stop: braking, then backing off
        self._collision_ticks = 0  # ticks since the collision stop
        if cfg.collision.enabled:
            model = CollisionModel(arm, cfg.collision.obstacles)
            self.collision = ReferenceDamper(model, cfg.collision, self.q_ref, cfg.dt_s)
            self._brake_guard = BrakeGuard(model, cfg.collision, self.q_ref,
                                           limits.a_max[:7], limits.j_max[:7])
            guard = self._brake_guard
            self._guard = lambda p, v, a: guard.safe(p[:7], v[:7], a[:7])
        self._margin_band = (arm.limits.q_min + cfg.ik.limit_margin,
                             arm.limits.q_max - cfg.ik.limit_margin)
        m = cfg.ik.limit_margin + 1e-4  # a reference this close to a bound is "at" it
        self._bound_band = (arm.limits.q_min + m, arm.limits.q_max - m)

    # -- inputs ----------------------------------------------------------------------------
    def set_target(self, p_world, quat_xyzw, stamp_ns: int) -> None:
        """Stream a TCP pose target (world frame) captured at `stamp_ns`.

        Raises:
            InvalidTarget: NaN/inf, wrong shape, bad quaternion, or a stamp older than the last.
        """
        try:
            target = pose_from(p_world, quat_xyzw)
            if stamp_ns < self.target_stamp_ns:
                raise InvalidTarget(
                    f"target stamp {stamp_ns} is older than the last one {self.target_stamp_ns}"
                )
        except InvalidTarget as exc:
            self.rejected[type(exc).__name__ + ":" + str(exc).split(":")[0]] += 1
            raise
        if self.mode is not Mode.SERVO:
            # resume from the arm's commanded state (it may still be braking): no jump
            self.q_ref = self.traj.position[:7]
            self.dq_ref = self.traj.velocity[:7]
            self.ddq_ref = self.traj.acceleration[:7]
            self._manip_prev = np.inf
            self._reset_guards()
        if self.mode is Mode.SERVO and self.target is not None and stamp_ns > self.target_stamp_ns:
            # a stream: move from where the interpolation is now to the new target over
            # the stream's period (a 30 Hz camera gives a step every 33 ms; stepping the
            # reference makes Ruckig's velocity feed-forward ring)
            self._target_from = self._interpolated(stamp_ns)
            self._target_period_ns = int(min(max(stamp_ns - self.target_stamp_ns, 1_000_000),
                                             100_000_000))
            self._target_turn = pin.log3(self._target_from.rotation.T @ target.rotation)
        else:
            self._target_from, self._target_period_ns = target, 0
        self.target, self.target_stamp_ns, self.mode = target, int(stamp_ns), Mode.SERVO

    def set_gripper(self, finger_m: float) -> None:
        """Finger position target [m] for each finger (0 = closed)."""
        if not np.isfinite(finger_m):
            self.rejected["gripper:not finite"] += 1
            raise InvalidTarget(f"gripper target must be finite, got {finger_m}")
        self.finger_target = min(max(float(finger_m), 0.0), self.arm.finger_travel)

    def move_to(self, target: pin.SE3, rng: np.random.Generator | None = None) -> bool:
        """Plan a far move: full IK solve, then a point-to-point joint move. False if unreachable."""
        check_pose(target)
        start = self.traj.position[:7]
        res = solve_ik_far(self.arm, start, target, self.config.ik, rng=rng)
        if res.status is not IkStatus.CONVERGED:
            return False
        if self._brake_guard is not None:
            if not self._brake_guard.path_clear(start, res.q):
                self.rejected["move:collision on the joint path"] += 1
                return False
            self._reset_guards()
        self._collision_braking, self._backing_off = False, False
        self._move_goal = res.q
        self.mode = Mode.MOVE
        return True

    def hold(self) -> None:
        """Decelerate smoothly and stay (the fist / stop command)."""
        if self.mode is not Mode.HOLD:
            self.traj.stop()
        self.mode = Mode.HOLD
        self._collision_braking, self._backing_off = False, False  # braking goes on, in hold

    def set_speed_scale(self, scale: float) -> None:
        """External speed scale in [0, 1] (e.g. human proximity)."""
        self.speed_scale = min(max(float(scale), 0.0), 1.0) if np.isfinite(scale) else 0.0

    # -- control tick ----------------------------------------------------------------------
    def step(self, now_ns: int) -> Tick:
        """One control period: returns the commanded joint state and the status."""
        status = Status.OK
        if self._collision_braking:
            return self._collision_brake()
        if self.mode is Mode.SERVO:
            status = self._servo(now_ns)
        if self.mode is Mode.MOVE and self._move_goal is not None:
            state = self.traj.update(np.append(self._move_goal, self.finger_target),
                                     guard=self._guard)
            if state.finished:
                self.mode = Mode.HOLD
        elif self.mode is Mode.SERVO:
            state = self._follow_reference()
        else:
            state = self._hold_update()
            if status not in (Status.STALE_INPUT, Status.COLLISION):
                status = Status.HOLD
        if self.traj.guarded:
            # braking later would take a pair inside its floor: this tick braked instead
            # (a far move is abandoned; a servo backs off once at rest)
            self.traj.stop()
            if self.mode is Mode.MOVE:
                self.mode = Mode.HOLD
            else:
                self._collision_braking, self._collision_ticks = True, 0
            status = Status.COLLISION
        if self.speed_scale < 1.0 and status is Status.OK:
            status = Status.DECELERATE_FOR_PROXIMITY
        return self._tick(state, status)

    def _tick(self, state, status: Status) -> Tick:
        self.status_counts[status] += 1
        return Tick(
            state.position[:7], state.velocity[:7], state.acceleration[:7],
            float(state.position[7]), status, self.mode, self.target_stamp_ns,
        )

    def _reset_guards(self) -> None:
        if self.collision is not None and self._brake_guard is not None:
            self.collision.reset(self.q_ref)
            self._brake_guard.reset(self.traj.position[:7])

    def _collision_brake(self) -> Tick:
        """A servo braked for a collision: to rest, then it backs straight away from what
        it came near (`ReferenceDamper.backoff`, at BACKOFF_RAD_S) until every pair is out
        of its stop distance, and follows the target again from there. A stop that has not
        cleared within BACKOFF_TICKS ends in hold.
        """
        self._collision_ticks += 1
        if self._collision_ticks > self.BACKOFF_TICKS:
            self.hold()  # still not clear: hold until the operator steers it again
            return self._tick(self._hold_update(), Status.COLLISION)
        if not self._backing_off:  # braking
            state = self.traj.update()
            if not self.traj.at_rest():
                return self._tick(state, Status.COLLISION)
            self._reference_at_rest(self.traj.position[:7])
            self._reset_guards()
            self._backing_off = True
            return self._tick(state, Status.COLLISION)  # backing off from the next tick
        dq = self.collision.backoff(self.q_ref, self.BACKOFF_RAD_S * self.config.dt_s)
        if dq is not None:
            q_new = self._within_margins(self.q_ref + dq)
            self.collision.accept(q_new)
            self._set_ref(q_new)
        state = self._follow_reference()
        if dq is None:  # clear: follow the target again from the next tick
            self._collision_braking, self._backing_off = False, False
            self._brake_guard.reset(state.position[:7])
        elif self.traj.guarded:
            self.traj.stop()
            self._backing_off = False
        return self._tick(state, Status.COLLISION)

    def _follow_reference(self):
        """One Ruckig update toward the joint reference, under the collision brake."""
        ref = self._ref8
        ref[0, :7], ref[0, 7] = self.q_ref, self.finger_target
        ref[1, :7], ref[2, :7] = self.dq_ref, self.ddq_ref  # the gripper's stay 0
        return self.traj.update(ref[0], ref[1], ref[2], guard=self._guard)

    def _reference_at_rest(self, q: np.ndarray) -> None:
        self.q_ref = q
        self.dq_ref, self.ddq_ref = np.zeros(self.arm.nq), np.zeros(self.arm.nq)

    def _hold_update(self):
        if self.traj.stopping:
            state = self.traj.update()
            if self.traj.at_rest():
                hold_at = state.position.copy()
                hold_at[7] = self.finger_target
                self.traj.reset(state.position)
                self.traj.update(hold_at)
            return state
        pos = self.traj.position
        pos[7] = self.finger_target
        return self.traj.update(pos)

    def _interpolated(self, now_ns: int) -> pin.SE3:
        """The target between the previous and the newest stream sample (first-order hold)."""
        if self._target_period_ns <= 0 or self._target_from is None:
            return self.target
        a = (now_ns - self.target_stamp_ns) / self._target_period_ns
        if a >= 1.0:
            return self.target
        a = max(a, 0.0)
        f, t = self._target_from, self.target
        rot = f.rotation @ pin.exp3(a * self._target_turn)
        return pin.SE3(rot, f.translation + a * (t.translation - f.translation))

    def _servo(self, now_ns: int) -> Status:
        cfg = self.config
        target = self._interpolated(now_ns) if self.target is not None else None
        if target is None:
            self.hold()
            return Status.HOLD
        if now_ns - self.target_stamp_ns > round(cfg.safety.stale_timeout_s * 1e9):
            self.hold()
            return Status.STALE_INPUT
        status = Status.OK
        p_clamped, clamped = cfg.safety.workspace.clamp(target.translation)
        if clamped:
            target = pin.SE3(target.rotation, p_clamped)
            status = Status.WORKSPACE_BOUND
        sing = cfg.safety.singularity
        sing_scale = sing.scale(self._manip_prev) if np.isfinite(self._manip_prev) else 1.0
        gain = min(1.0, cfg.servo_gain * cfg.dt_s)
        scale = self.speed_scale * max(sing_scale, cfg.safety.min_singularity_scale)
        res = ik_step(
            self.arm, self.q_ref, target, cfg.ik, cfg.dt_s, scale, gain=gain, dq_prev=self.dq_ref
        )
        if res.manipulability < sing.halt and res.manipulability < self._manip_prev:
            status = Status.HALT_FOR_SINGULARITY  # moving deeper into it: keep q_ref
            self._set_ref(self.q_ref)
            if self.collision is not None:
                self.collision.accept(self.q_ref)
        else:
            q_new, damped = res.q, 0
            if self.collision is not None:
                q_new, damped = self._damped(res.q)
            at_bound = self._set_ref(q_new)
            if damped and status in (Status.OK, Status.WORKSPACE_BOUND):
                status = Status.DECELERATE_FOR_COLLISION
            elif res.status is IkStatus.UNREACHABLE and status is Status.OK:
                status = Status.UNREACHABLE
            elif sing_scale < 1.0 and status is Status.OK:
                status = Status.DECELERATE_FOR_SINGULARITY
            elif status is Status.OK and at_bound:
                status = Status.JOINT_BOUND
        self._manip_prev = res.manipulability
        return status

    def _damped(self, q_new: np.ndarray) -> tuple[np.ndarray, int]:
        """The IK step within the collision damper, the joint margins and speeds."""
        damper = self.collision
        dq, damped = damper.constrain(self.q_ref, q_new - self.q_ref)
        if damped:
            vmax = self.arm.limits.v_max * self.config.dt_s
            over = float(np.max(np.abs(dq) / vmax))
            if over > 1.0:
                dq /= over  # uniform: a closing bound still holds, a push-out is slower
            q_new = self._within_margins(self.q_ref + dq)
        damper.accept(q_new)
        return q_new, damped

    def _within_margins(self, q: np.ndarray) -> np.ndarray:
        """`q` within the joint margins, or no further out than the reference already is."""
        lo, hi = self._margin_band
        return np.minimum(np.maximum(q, np.minimum(lo, self.q_ref)), np.maximum(hi, self.q_ref))

    def _set_ref(self, q_new: np.ndarray) -> bool:
        """Step the joint reference to q_new; returns whether it is at a joint bound."""
        dt = self.config.dt_s
        tau = self.config.ff_accel_tau_s
        # the acceleration feed-forward is low-passed: a noisy 30 Hz stream makes the
        # reference's velocity step at every sample, and fed raw to Ruckig those steps
        # ring (TCP jitter 5x the target noise; 2x with 60 ms). A joint whose reference
        # stopped (held at a bound) must not ask Ruckig for a state "at rest but
        # accelerating": Ruckig has no profile for it.
        dq_new, ddq_new = np.empty(len(q_new)), np.empty(len(q_new))
        at_bound = next_reference(q_new, self.q_ref, self.dq_ref, self.ddq_ref, dt,
                                  1.0 if tau <= 0 else dt / (tau + dt), *self._bound_band,
                                  dq_new, ddq_new)
        self.q_ref, self.dq_ref, self.ddq_ref = q_new, dq_new, ddq_new
        return at_bound
