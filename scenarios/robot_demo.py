"""Robot demo: the TCP follows a scripted figure-eight, then picks and places one part.

Everything runs in lockstep at the control period (1 kHz): script → controller
(IK + Ruckig) → PyBullet. The TCP is measured in the simulator, not through
our FK, so the tracking error includes the simulated joint servos.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from robot.controller import Controller, ControllerConfig
from robot.model import ArmModel
from robot.safety import Status
from robot.sim import SimWorld
from scenarios.report import limit_violations

GRIP_OPEN = 0.03  # [m] per finger
GRIP_CLOSED = 0.0


@dataclass(frozen=True)
class DemoConfig:
    """The scripted motion."""

    eight_centre: tuple[float, float, float] = (0.55, 0.0, 0.45)  # [m]
    eight_size: float = 0.15  # [m] half width of the figure-eight
    eight_period_s: float = 6.0
    eight_periods: int = 2
    pick_part: str = "part_1"
    place_at: tuple[float, float] = (0.55, 0.05)  # [m] x, y on the table
    segment_s: float = 1.5  # duration of each pick-and-place move


def _min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)


class _Recorder:
    def __init__(self):
        self.rows: list[tuple] = []

    def add(self, t, phase, target, actual, tick):
        self.rows.append((t, phase, target.copy(), actual.copy(), tick.q.copy(), tick.dq.copy(),
                          tick.ddq.copy(), int(tick.status)))

    def arrays(self):
        t = np.array([r[0] for r in self.rows])
        phase = np.array([r[1] for r in self.rows])
        return (t, phase, np.array([r[2] for r in self.rows]), np.array([r[3] for r in self.rows]),
                np.array([r[4] for r in self.rows]), np.array([r[5] for r in self.rows]),
                np.array([r[6] for r in self.rows]), np.array([r[7] for r in self.rows]))


def run(out_dir: Path, config: DemoConfig = DemoConfig(), plot: bool = True) -> dict:
    """Run the demo; write metrics.json and a PNG into `out_dir`; return the metrics."""
    out_dir.mkdir(parents=True, exist_ok=True)
    arm = ArmModel()
    ctrl_cfg = ControllerConfig()
    dt = ctrl_cfg.dt_s
    q0 = arm.q_home()
    wall0 = time.perf_counter()
    rec = _Recorder()
    with SimWorld() as world:
        world.reset_arm(q0, GRIP_OPEN)
        ctl = Controller(arm, q0, ctrl_cfg)
        R_down = arm.fk(q0).rotation  # TCP z axis pointing down, fingers closing along world y
        quat = pin.Quaternion(R_down).coeffs()
        k = 0

        def tick(target_p, phase, finger=None):
            nonlocal k
            if finger is not None:
                ctl.set_gripper(finger)
            stamp = k * round(dt * 1e9)
            ctl.set_target(target_p, quat, stamp)
            t = ctl.step(stamp)
            world.command(t.q, t.dq, t.finger)
            world.step()
            rec.add(k * dt, phase, target_p, world.link_pose("tcp")[0], t)
            k += 1

        def move(p_from, p_to, duration, phase, finger=None):
            n = round(duration / dt)
            for i in range(n):
                tick(p_from + (p_to - p_from) * _min_jerk((i + 1) / n), phase, finger)
            return p_to

        # 1. Figure-eight (lemniscate of Gerono) in the y-z plane, after a smooth approach.
        c = np.array(config.eight_centre)
        start = arm.fk(q0).translation
        p = move(start, c, 1.5, "approach")
        w = 2 * np.pi / config.eight_period_s
        n = round(config.eight_periods * config.eight_period_s / dt)
        for i in range(n):
            s = (i + 1) * dt
            amp = config.eight_size * min(1.0, s / 1.0)  # ease in over the first second
            p = c + amp * np.array([0.0, np.sin(w * s), np.sin(w * s) * np.cos(w * s)])
            tick(p, "eight")
        # 2. Pick and place.
        part = world.parts[config.pick_part]
        part_p, _ = world.body_pose(part)
        above = part_p + [0, 0, 0.15]
        grasp = part_p.copy()
        place = np.array([config.place_at[0], config.place_at[1], part_p[2]])
        seg = config.segment_s
        p = move(p, above, seg, "pick", GRIP_OPEN)
        p = move(p, grasp, seg, "pick")
        for _ in range(round(0.6 / dt)):
            tick(p, "pick", GRIP_CLOSED)
        p = move(p, above, seg, "carry")
        lifted = float(world.body_pose(part)[0][2] - part_p[2])
        p = move(p, place + [0, 0, 0.15], seg, "carry")
        p = move(p, place + [0, 0, 0.005], seg, "place")
        for _ in range(round(0.6 / dt)):
            tick(p, "place", GRIP_OPEN)
        p = move(p, place + [0, 0, 0.15], seg, "retreat")
        for _ in range(round(0.5 / dt)):
            tick(p, "retreat")
        placed_p, _ = world.body_pose(part)
        rejected = sum(ctl.rejected.values())
        filter_hits = ctl.traj.filter_interventions
    wall = time.perf_counter() - wall0
    t, phase, target, actual, Q, DQ, DDQ, status = rec.arrays()
    metrics = _metrics(arm, ctrl_cfg, phase, target, actual, Q, DQ, DDQ, status, dt)
    metrics.update(
        pick_place={
            "part": config.pick_part,
            "lifted_m": round(lifted, 4),
            "placement_error_m": round(float(np.linalg.norm(placed_p[:2] - place[:2])), 4),
            "success": bool(lifted > 0.05 and np.linalg.norm(placed_p[:2] - place[:2]) < 0.02),
        },
        duration_s=round(float(t[-1]), 3),
        wall_s=round(wall, 2),
        rejected_targets=rejected,
        safety_filter_ticks=filter_hits,
    )
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    if plot:
        _plot(out_dir / "tracking.png", t, phase, target, actual, DQ, arm)
    return metrics


def _metrics(arm, cfg, phase, target, actual, Q, DQ, DDQ, status, dt) -> dict:
    err = np.linalg.norm(actual - target, axis=1)
    eight = phase == "eight"
    jerk = np.diff(DDQ, axis=0) / dt
    lim = arm.limits
    violations = limit_violations(Q, DQ, DDQ, lim.q_min, lim.q_max, lim.v_max, cfg.a_max,
                                  cfg.j_max, dt)
    names = {int(s): s.label for s in Status}
    counts = {names[int(s)]: int(n) for s, n in zip(*np.unique(status, return_counts=True))}
    return {
        "tracking_rms_mm": {
            "figure_eight": round(float(np.sqrt(np.mean(err[eight] ** 2)) * 1e3), 3),
            "all": round(float(np.sqrt(np.mean(err**2)) * 1e3), 3),
            "max_figure_eight": round(float(err[eight].max() * 1e3), 3),
        },
        "max_ratio_to_limit": {
            "velocity": round(float(np.max(np.abs(DQ) / lim.v_max)), 4),
            "acceleration": round(float(np.max(np.abs(DDQ)) / cfg.a_max), 4),
            "jerk": round(float(np.max(np.abs(jerk)) / cfg.j_max), 4),
        },
        "limits": {"a_max_rad_s2": cfg.a_max, "j_max_rad_s3": cfg.j_max,
                   "v_max_rad_s": [round(v, 4) for v in lim.v_max.tolist()]},
        "limit_violations": violations,
        "status_ticks": counts,
    }


def _plot(path: Path, t, phase, target, actual, DQ, arm) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    eight = phase == "eight"
    ax = axes[0]
    ax.plot(target[eight, 1], target[eight, 2], "k--", lw=1, label="target")
    ax.plot(actual[eight, 1], actual[eight, 2], "tab:orange", lw=1.2, label="TCP (PyBullet)")
    ax.set(xlabel="y [m]", ylabel="z [m]", title="figure-eight, y-z plane", aspect="equal")
    ax.legend(loc="upper right")
    ax = axes[1]
    pp = ~eight & (phase != "approach")
    ax.plot(target[pp, 1], target[pp, 2], "k--", lw=1, label="target")
    ax.plot(actual[pp, 1], actual[pp, 2], "tab:blue", lw=1.2, label="TCP (PyBullet)")
    ax.set(xlabel="y [m]", ylabel="z [m]", title="pick and place, side view", aspect="equal")
    ax.legend(loc="upper right")
    ax = axes[2]
    ratio = np.abs(DQ) / arm.limits.v_max
    for j in range(7):
        ax.plot(t, ratio[:, j], lw=0.8, label=f"A{j + 1}")
    ax.axhline(1.0, color="r", lw=1)
    ax.set(xlabel="t [s]", ylabel="|dq| / v_max", title="joint speed vs limit", ylim=(0, 1.1))
    ax.legend(ncol=4, fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
