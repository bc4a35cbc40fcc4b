"""`gesturearm bench robot`: IK accuracy and speed against PyBullet's IK, Ruckig and tick cost.

Targets are reachable by construction (the FK of a configuration inside the
limits). Errors are measured with the FK of the returned configuration, and a
solution counts as a success only if it is within 0.1 mm / 0.1 deg and inside
the joint limits. Times are per call, median and p99, one run side by side.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet as p
from tqdm import tqdm

from robot.collision import CollisionConfig
from robot.controller import Controller, ControllerConfig
from robot.ik import IkConfig, solve_ik, solve_ik_far
from robot.model import ArmModel
from robot.trajectory import JointTrajectory, TrajectoryLimits
from scenarios.report import p50_p99, write_results

OK_POS_M = 1e-4
OK_ROT_RAD = np.radians(0.1)


def _near_target(arm: ArmModel, q0: np.ndarray, rng, dp=0.01, dr=np.radians(5)) -> pin.SE3:
    """A pose reached by a small joint move from q0, scaled so the TCP moves 1 cm or 5 deg."""
    d = rng.normal(size=7)
    d /= np.linalg.norm(d)
    T0 = arm.fk(q0)
    lo, hi = 0.0, 1.0
    for _ in range(30):
        s = (lo + hi) / 2
        T = arm.fk(arm.clip(q0 + s * d, np.radians(2)))
        m = max(np.linalg.norm(T.translation - T0.translation) / dp,
                np.linalg.norm(pin.log3(T0.rotation.T @ T.rotation)) / dr)
        lo, hi = (s, hi) if m < 1 else (lo, s)
    return arm.fk(arm.clip(q0 + lo * d, np.radians(2)))


def _cases(arm: ArmModel, n: int, seed: int):
    rng = np.random.default_rng(seed)
    track, far = [], []
    for _ in range(n):
        q0 = arm.random_q(rng, np.radians(2))
        track.append((q0, _near_target(arm, q0, rng)))
    for _ in range(n):
        far.append((arm.random_q(rng), arm.fk(arm.random_q(rng, np.radians(3)))))
    return track, far


def _summary(times_s, errs, ok) -> dict:
    t = np.array(times_s) * 1e6
    pe = np.array([e[0] for e in errs]) * 1e3
    re = np.degrees([e[1] for e in errs])
    return {
        "success_rate": round(float(np.mean(ok)), 4),
        "time_us": p50_p99(t),
        "pos_err_mm": {"p50": float(f"{np.percentile(pe, 50):.3g}"), "max": float(f"{pe.max():.3g}")},
        "rot_err_deg": {"p50": float(f"{np.percentile(re, 50):.3g}"), "max": float(f"{re.max():.3g}")},
    }


def _errors(arm: ArmModel, q: np.ndarray, target: pin.SE3) -> tuple[tuple[float, float], bool]:
    T = arm.fk(q)
    pe = float(np.linalg.norm(T.translation - target.translation))
    re = float(np.linalg.norm(pin.log3(T.rotation.T @ target.rotation)))
    inside = bool(np.all(q >= arm.limits.q_min - 1e-9) and np.all(q <= arm.limits.q_max + 1e-9))
    return (pe, re), bool(pe <= OK_POS_M and re <= OK_ROT_RAD and inside)


def bench_ours(arm, cases, far: bool, seed: int = 0) -> dict:
    """Our IK: `solve_ik` for tracking, `solve_ik_far` (restarts) for far targets."""
    rng = np.random.default_rng(seed)
    cfg = IkConfig()
    times, errs, oks = [], [], []
    for q0, target in tqdm(cases, desc="ik far" if far else "ik track", leave=False):
        t0 = time.perf_counter()
        res = solve_ik_far(arm, q0, target, cfg, rng=rng) if far else solve_ik(arm, q0, target, cfg)
        times.append(time.perf_counter() - t0)
        e, ok = _errors(arm, res.q, target)
        errs.append(e)
        oks.append(ok)
    return _summary(times, errs, oks)


def bench_pybullet(arm, cases, max_iters: int, threshold: float, desc: str) -> dict:
    """pybullet.calculateInverseKinematics (null-space variant, with the joint limits)."""
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(arm.urdf_path), useFixedBase=True, physicsClientId=cid)
        n_joints = p.getNumJoints(body, physicsClientId=cid)
        links = {p.getJointInfo(body, j, physicsClientId=cid)[12].decode(): j for j in range(n_joints)}
        movable = [j for j in range(n_joints)
                   if p.getJointInfo(body, j, physicsClientId=cid)[2] != p.JOINT_FIXED]
        lower = list(arm.limits.q_min) + [0.0, 0.0]
        upper = list(arm.limits.q_max) + [arm.finger_travel] * 2
        ranges = [u - lo for u, lo in zip(upper, lower)]
        times, errs, oks = [], [], []
        for q0, target in tqdm(cases, desc=desc, leave=False):
            for j, qj in zip(movable[:7], q0):  # seed by resetJointState (see PITFALLS.md)
                p.resetJointState(body, j, float(qj), physicsClientId=cid)
            quat = pin.Quaternion(target.rotation).coeffs()
            t0 = time.perf_counter()
            sol = p.calculateInverseKinematics(
                body, links["tcp"], target.translation.tolist(), quat.tolist(),
                lowerLimits=lower, upperLimits=upper, jointRanges=ranges,
                restPoses=list(q0) + [0.0, 0.0], maxNumIterations=max_iters,
                residualThreshold=threshold, physicsClientId=cid,
            )
            times.append(time.perf_counter() - t0)
            e, ok = _errors(arm, np.array(sol[:7]), target)
            errs.append(e)
            oks.append(ok)
        return _summary(times, errs, oks)
    finally:
        p.disconnect(physicsClientId=cid)


def bench_ruckig(arm, n: int, seed: int) -> dict:
    """One online update (8 DoF, safety filter on) with a target that changes every tick."""
    rng = np.random.default_rng(seed)
    lim = TrajectoryLimits.for_arm(arm.limits.v_max, q_min=arm.limits.q_min, q_max=arm.limits.q_max)
    traj = JointTrajectory(lim, 1e-3, np.append(arm.q_home(), 0.02))
    target = np.append(arm.q_home(), 0.02)
    times = []
    for k in range(n):
        if k % 100 == 0:
            target = np.append(arm.random_q(rng, np.radians(10)), 0.02)
        goal = target + rng.normal(scale=1e-3, size=8)
        t0 = time.perf_counter()
        traj.update(goal)
        times.append(time.perf_counter() - t0)
    return p50_p99(np.array(times) * 1e6)


def bench_tick(arm, n: int, collision: bool = True) -> dict:
    """One controller tick (IK step + Ruckig update, with or without the link collision
    check) following a moving pose target.
    """
    q0 = arm.q_home()
    ctl = Controller(arm, q0, ControllerConfig(collision=CollisionConfig(enabled=collision)))
    T0 = arm.fk(q0)
    quat = pin.Quaternion(T0.rotation).coeffs()
    times = []
    for k in range(n):
        s = k * 1e-3
        pos = T0.translation + 0.1 * np.array([0.0, np.sin(s), np.sin(s) * np.cos(s)])
        stamp = k * 1_000_000
        t0 = time.perf_counter()
        ctl.set_target(pos, quat, stamp)
        ctl.step(stamp)
        times.append(time.perf_counter() - t0)
    return p50_p99(np.array(times) * 1e6)


def run(n: int = 1000, seed: int = 0, ticks: int = 20000) -> dict:
    """All robot benchmarks; returns the result dictionary."""
    arm = ArmModel()
    track, far = _cases(arm, n, seed)
    return {
        "n_targets": n,
        "success_criterion": "within 0.1 mm and 0.1 deg (FK of the result) and inside the limits",
        "ik_track": bench_ours(arm, track, far=False),
        "ik_far": bench_ours(arm, far, far=True, seed=seed),
        "pybullet_ik": {
            "settings": "maxNumIterations=100, residualThreshold=1e-6, limits, seeded by resetJointState",
            "track": bench_pybullet(arm, track, 100, 1e-6, "pybullet track"),
            "far": bench_pybullet(arm, far, 100, 1e-6, "pybullet far"),
        },
        "pybullet_ik_default": {
            "settings": "defaults (20 iterations, residualThreshold=1e-4), limits",
            "track": bench_pybullet(arm, track, 20, 1e-4, "pybullet track (default)"),
            "far": bench_pybullet(arm, far, 20, 1e-4, "pybullet far (default)"),
        },
        "ruckig_update_us": bench_ruckig(arm, ticks, seed),
        "tick_us": bench_tick(arm, ticks),
        "tick_no_collision_us": bench_tick(arm, ticks, collision=False),
    }


def markdown(res: dict) -> str:
    """A short table of the results."""
    rows = [("ours, tracking (1 cm / 5 deg)", res["ik_track"]),
            ("pybullet, tracking", res["pybullet_ik"]["track"]),
            ("pybullet default, tracking", res["pybullet_ik_default"]["track"]),
            ("ours, far (random starts)", res["ik_far"]),
            ("pybullet, far", res["pybullet_ik"]["far"]),
            ("pybullet default, far", res["pybullet_ik_default"]["far"])]
    out = ["| IK | success | time p50 / p99 [us] | pos err p50 / max [mm] | rot err p50 / max [deg] |",
           "| --- | --- | --- | --- | --- |"]
    for name, r in rows:
        out.append(
            f"| {name} | {100 * r['success_rate']:.1f} % | {r['time_us']['p50']} / {r['time_us']['p99']} "
            f"| {r['pos_err_mm']['p50']} / {r['pos_err_mm']['max']} "
            f"| {r['rot_err_deg']['p50']} / {r['rot_err_deg']['max']} |"
        )
    ru, tk = res["ruckig_update_us"], res["tick_us"]
    nc = res["tick_no_collision_us"]
    out += ["", "| loop | p50 [us] | p99 [us] |", "| --- | --- | --- |",
            f"| Ruckig update (8 DoF, safety filter) | {ru['p50']} | {ru['p99']} |",
            f"| control tick (IK step + collision check + Ruckig) | {tk['p50']} | {tk['p99']} |",
            f"| control tick without the collision check | {nc['p50']} | {nc['p99']} |"]
    return "\n".join(out) + "\n"


def main(json_path: Path, n: int, seed: int) -> dict:
    """Run, write JSON and a markdown table next to it, print the table."""
    res = run(n=n, seed=seed)
    write_results(json_path, res, markdown(res), page="bench-robot" if n >= 1000 else None)
    return res
