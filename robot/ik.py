"""Inverse kinematics of the TCP with Pinocchio: a differential step and full solves.

`ik_step` is one damped-least-squares step toward a pose target, called every
control tick for streaming targets: joint position bounds (with a margin) are
enforced by freezing a joint at its bound and solving again with the others,
velocity bounds by scaling the whole step (the Cartesian direction is kept),
damping grows as manipulability falls (Nakamura), and a null-space task pulls
the joints toward a posture away from their limits. `solve_ik` iterates the
step until the error is below tolerance; `solve_ik_far` adds restarts from
random configurations for far targets. Every result is an `IkResult` with a
status, and `q` is always finite and inside the limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from functools import lru_cache
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from robot import ik_kernels as kernels
from robot.errors import InvalidTarget
from robot.model import ArmModel

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
SHOULDER_Z = 0.36  # [m] height of A2, centre of the reachable sphere
REACH = 0.42 + 0.40 + 0.126 + 0.085  # [m] A2 to the TCP with the arm straight
_SHOULDER = np.array([0.0, 0.0, SHOULDER_Z])
_EYE3 = np.eye(3)
_NO_PREV = np.zeros(7)  # dq_prev not given (not read)


class IkStatus(IntEnum):
    """Outcome of an IK call, best first."""

    CONVERGED = 0  # error within tolerance
    PROGRESSING = 1  # a step toward the target (gain < 1), no bound in the way
    LIMITED = 2  # a joint position or velocity bound shortened the step
    NEAR_SINGULARITY = 3  # manipulability below the threshold: damped, slower
    UNREACHABLE = 4  # no configuration within the limits reaches the target


class IkResult(NamedTuple):
    """Result of an IK call. Errors are what remains at `q`."""

    q: np.ndarray  # [rad], inside the limits
    status: IkStatus
    pos_err: float  # [m]
    rot_err: float  # [rad]; 0 when orientation is not weighted
    iterations: int
    manipulability: float  # sqrt(det(J J^T)) at the input configuration


@dataclass(frozen=True)
class IkConfig:
    """Weights, tolerances and safety margins of the IK."""

    pos_weight: float = 1.0
    rot_weight: float = 1.0  # 0: position only (pointing targets)
    tol_pos: float = 1e-5  # [m]
    tol_rot: float = 1e-4  # [rad]
    limit_margin: float = np.radians(2.0)  # [rad] kept from every position limit
    damping_min: float = 1e-4  # always-on damping
    damping_max: float = 0.08  # damping reached at zero manipulability
    manip_threshold: float = 0.02  # below this, damping grows and status says so
    posture_rate: float = 0.5  # [1/s] streaming: null-space pull toward `posture`
    max_step: float = 0.5  # [rad] largest joint change of one solve iteration
    lm_damping: float = 0.1  # solves: damping^2 = lm_damping * |error|^2 (Sugihara)
    a_brake: float = 2.0  # [rad/s^2] streaming: speed toward a bound <= sqrt(2 a_brake d)
    a_ref: float = 8.0  # [rad/s^2] streaming: acceleration of the joint reference


def pose_from(p_world: np.ndarray, quat_xyzw: np.ndarray) -> pin.SE3:
    """A validated pose from a position [m] and a quaternion (x, y, z, w).

    Raises:
        InvalidTarget: wrong shape, NaN/inf, or a quaternion far from unit norm.
    """
    p_arr = np.asarray(p_world, dtype=float)
    q_arr = np.asarray(quat_xyzw, dtype=float)
    if p_arr.shape != (3,):
        raise InvalidTarget(f"position must have shape (3,), got {p_arr.shape}")
    if q_arr.shape != (4,):
        raise InvalidTarget(f"quaternion must have shape (4,) as (x, y, z, w), got {q_arr.shape}")
    x, y, z, w = q_list = q_arr.tolist()  # plain floats: called at every control tick
    if not all(map(math.isfinite, p_arr.tolist() + q_list)):
        raise InvalidTarget(f"target has NaN or inf: p={p_arr.tolist()}, q={q_list}")
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if abs(norm - 1.0) > 1e-3:
        raise InvalidTarget(f"quaternion norm is {norm:.6f}, expected 1 (within 1e-3)")
    return pin.SE3(pin.Quaternion(w / norm, x / norm, y / norm, z / norm).toRotationMatrix(),
                   p_arr)


def check_pose(target: pin.SE3) -> None:
    """Raise InvalidTarget unless `target` is finite with a proper rotation."""
    M = target.homogeneous
    if not np.isfinite(M).all():
        raise InvalidTarget("target pose has NaN or inf")
    R = M[:3, :3]
    if np.abs(R.T @ R - _EYE3).max() > 1e-6 or np.linalg.det(R) < 0:
        raise InvalidTarget("target rotation is not orthonormal with det +1")


def reachable(target: pin.SE3) -> bool:
    """Cheap necessary condition: the TCP position lies within the arm's reach sphere."""
    d = target.translation - _SHOULDER
    return float(d @ d) <= REACH * REACH


class _Task(NamedTuple):
    err: np.ndarray  # weighted task error (3 or 6)
    jac: np.ndarray  # weighted Jacobian (3 or 6, 7)
    pos_err: float
    rot_err: float
    manip: float  # sqrt(det(J J^T)) of the weighted Jacobian


@lru_cache(maxsize=64)
def _row_weights(cfg: IkConfig) -> np.ndarray:
    if cfg.rot_weight > 0.0:
        return np.repeat([cfg.pos_weight, cfg.rot_weight], 3)
    return np.full(3, cfg.pos_weight)


def _task(
    arm: ArmModel, q: np.ndarray, target: pin.SE3, cfg: IkConfig, need_manip: bool = True
) -> _Task:
    J = pin.computeFrameJacobian(arm.model, arm.data, q, arm.tcp_id, LWA)
    cur = pin.updateFramePlacement(arm.model, arm.data, arm.tcp_id)
    e_pos = target.translation - cur.translation
    unit = cfg.pos_weight == 1.0 and cfg.rot_weight in (0.0, 1.0)
    if cfg.rot_weight > 0.0:
        R = cur.rotation
        e_rot = R @ pin.log3(R.T @ target.rotation)
        err, jac = np.concatenate((e_pos, e_rot)), J
        rot_err = float(np.sqrt(e_rot @ e_rot))
    else:
        err, jac, rot_err = e_pos, J[:3], 0.0
    if not unit:
        w = _row_weights(cfg)
        err, jac = err * w, jac * w[:, None]
    manip = np.nan
    if need_manip:
        manip = kernels.manipulability(jac)
    return _Task(err, jac, float(np.sqrt(e_pos @ e_pos)), rot_err, manip)


def _damping(manip: float, cfg: IkConfig) -> float:
    """Damping for a streaming step: grows as manipulability falls (Nakamura)."""
    lam2 = cfg.damping_min**2
    if manip < cfg.manip_threshold:
        lam2 += (cfg.damping_max * (1.0 - manip / cfg.manip_threshold)) ** 2
    return lam2


def _bounded_step(task: _Task, lam2: float, lo: np.ndarray, hi: np.ndarray,
                  gain: float = 1.0) -> tuple[np.ndarray, bool]:
    """The DLS step toward `gain` x the error, with every joint that would cross a bound
    frozen at it and the rest solved again (`robot.ik_kernels.bounded_step`); also says
    whether a bound was hit.
    """
    dq = np.empty(task.jac.shape[1])
    err = task.err if gain == 1.0 else gain * task.err
    hit = kernels.bounded_step(task.jac, err, lam2, lo, hi, dq)
    return dq, hit


def ik_step(
    arm: ArmModel, q: np.ndarray, target: pin.SE3, cfg: IkConfig = IkConfig(),
    dt_s: float | None = None, v_scale: float = 1.0, posture: np.ndarray | None = None,
    gain: float = 1.0, dq_prev: np.ndarray | None = None,
) -> IkResult:
    """One bounded damped-least-squares step from `q` toward `target`.

    Args:
        arm: the model.
        q: current joint positions [rad].
        target: TCP pose in the world frame (validated by the caller or `pose_from`).
        cfg: weights, tolerances and margins.
        dt_s: control period [s]; when given, |dq| <= v_scale * v_max * dt_s (the whole
            step is scaled, keeping its Cartesian direction) and joints slow down into
            their margins (velocity damper).
        v_scale: speed scaling in [0, 1] (safety, singularity).
        posture: null-space posture target [rad], pulled toward at `cfg.posture_rate`
            when `dt_s` is given; the middle of the range by default.
        gain: fraction in (0, 1] of the pose error this step aims to remove.
        dq_prev: the previous step's joint velocity [rad/s]; with `dt_s`, the step's
            velocity stays within `cfg.a_ref * dt_s` of it (a smooth reference).

    Returns:
        IkResult whose errors are the linear prediction at the returned `q`.
    """
    lim = arm.limits
    task = _task(arm, q, target, cfg)
    lam2 = _damping(task.manip, cfg)
    if dt_s is None:
        lo = np.minimum(lim.q_min + cfg.limit_margin - q, 0.0)  # never push further out
        hi = np.maximum(lim.q_max - cfg.limit_margin - q, 0.0)  # if already out
        dq, limited = _bounded_step(task, lam2, lo, hi, gain)
        q_new = arm.clip(q + dq)
        remaining = task.err - task.jac @ (q_new - q)
    else:
        # Streaming: the step, velocity and acceleration bounds scale it uniformly (the
        # first keeps the Cartesian direction, the second blends from the previous step),
        # so redundancy is never re-chosen under a bound, which would chatter. Only the
        # position margins, with the velocity damper (the reference decelerates into the
        # margin at a_brake, so the jerk-limited trajectory that follows it can stop
        # before the hard limit), freeze joints and re-solve with the others.
        post = lim.q_mid if posture is None else np.asarray(posture, dtype=float)
        vmax = max(v_scale, 0.0) * dt_s * lim.v_max
        prev = _NO_PREV if dq_prev is None else dq_prev * dt_s
        q_new, remaining = np.empty(len(q)), np.empty(len(task.err))
        limited = kernels.streaming_step(
            task.jac, task.err, gain, lam2, q, lim.q_min, lim.q_max, cfg.limit_margin, post,
            cfg.posture_rate * dt_s, vmax, prev, dq_prev is not None, cfg.a_ref * dt_s * dt_s,
            cfg.a_brake, dt_s, q_new, remaining)
    r_pos, r_rot = remaining[:3], remaining[3:]
    pos_err = math.sqrt(r_pos @ r_pos) / cfg.pos_weight
    rot_err = math.sqrt(r_rot @ r_rot) / cfg.rot_weight if cfg.rot_weight > 0 else 0.0
    if not reachable(target):
        status = IkStatus.UNREACHABLE
    elif pos_err <= cfg.tol_pos and rot_err <= cfg.tol_rot:
        status = IkStatus.CONVERGED
    elif task.manip < cfg.manip_threshold:
        status = IkStatus.NEAR_SINGULARITY
    elif limited:
        status = IkStatus.LIMITED
    else:
        status = IkStatus.PROGRESSING
    return IkResult(q_new, status, pos_err, rot_err, 1, task.manip)


def _iterate(
    arm: ArmModel, q0: np.ndarray, target: pin.SE3, cfg: IkConfig, max_iters: int, patience: int,
) -> tuple[np.ndarray, _Task, int, bool, float]:
    """Newton-like DLS iterations within the limits; returns the best configuration found."""
    lim = arm.limits
    q = arm.clip(q0, cfg.limit_margin)
    task = _task(arm, q, target, cfg)
    best_q, best_task, best_cost, stall = q, task, np.inf, 0
    manip0 = task.manip
    for it in range(max_iters):
        if it > 0:
            task = _task(arm, q, target, cfg, need_manip=False)
        cost = task.pos_err / cfg.tol_pos + task.rot_err / cfg.tol_rot
        if cost < best_cost - 1e-9:
            best_q, best_task, best_cost, stall = q, task, cost, 0
        else:
            stall += 1
        if task.pos_err <= cfg.tol_pos and task.rot_err <= cfg.tol_rot:
            return q, task, it + 1, True, manip0
        if stall >= patience:
            break
        lo = lim.q_min + cfg.limit_margin - q
        hi = lim.q_max - cfg.limit_margin - q
        # Levenberg-Marquardt damping (Sugihara 2011): large far away, ~0 at the solution.
        lam2 = cfg.damping_min**2 + cfg.lm_damping * float(task.err @ task.err)
        dq, _ = _bounded_step(task, lam2, lo, hi)
        big = float(np.max(np.abs(dq)))
        if big > cfg.max_step:
            dq *= cfg.max_step / big
        q = arm.clip(q + dq, cfg.limit_margin)
    return best_q, best_task, max_iters, False, manip0


def solve_ik(
    arm: ArmModel, q0: np.ndarray, target: pin.SE3, cfg: IkConfig = IkConfig(),
    max_iters: int = 50,
) -> IkResult:
    """Iterate bounded DLS steps from `q0` until the target is within tolerance.

    Suited to targets near the current pose (tracking). Returns the best
    configuration found; status UNREACHABLE when it did not converge.
    """
    check_pose(target)
    q, task, iters, ok, manip0 = _iterate(arm, q0, target, cfg, max_iters, patience=8)
    if ok:
        status = IkStatus.CONVERGED
    elif _task(arm, q, target, cfg).manip < cfg.manip_threshold:
        status = IkStatus.NEAR_SINGULARITY
    else:
        status = IkStatus.UNREACHABLE
    return IkResult(q, status, task.pos_err, task.rot_err, iters, manip0)


def solve_ik_far(
    arm: ArmModel, q_seed: np.ndarray, target: pin.SE3, cfg: IkConfig = IkConfig(),
    rng: np.random.Generator | None = None, max_restarts: int = 20, iters_per_start: int = 60,
) -> IkResult:
    """Solve for a far target: the seed first, then restarts from random configurations.

    Returns the first converged solution, or the best one with status UNREACHABLE.
    """
    check_pose(target)
    if not reachable(target):
        q = arm.clip(q_seed, cfg.limit_margin)
        task = _task(arm, q, target, cfg)
        return IkResult(q, IkStatus.UNREACHABLE, task.pos_err, task.rot_err, 0, task.manip)
    rng = rng if rng is not None else np.random.default_rng(0)
    best = IkResult(np.asarray(q_seed, dtype=float), IkStatus.UNREACHABLE, np.inf, np.inf, 0, 0.0)
    total = 0
    start = np.asarray(q_seed, dtype=float)
    for attempt in range(max_restarts + 1):
        if attempt > 0:
            start = arm.random_q(rng, cfg.limit_margin)
        q, task, iters, ok, manip0 = _iterate(arm, start, target, cfg, iters_per_start, patience=8)
        total += iters
        if ok:
            return IkResult(q, IkStatus.CONVERGED, task.pos_err, task.rot_err, total, manip0)
        if task.pos_err + task.rot_err < best.pos_err + best.rot_err:
            best = IkResult(q, IkStatus.UNREACHABLE, task.pos_err, task.rot_err, total, manip0)
    return best._replace(iterations=total)
