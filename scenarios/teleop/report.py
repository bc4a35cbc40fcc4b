"""A teleop run's report for people: the markdown summary and the PNG plots."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robot.safety import Status
from scenarios.teleop import script
from scenarios.teleop.config import TeleopRunConfig


def write_plots(out_dir: Path, node, frames_log, tcp_log, metrics, cfg, ref, ref_t) -> None:
    """teleop.png: the hand and the TCP over time, the status and the gestures acted on."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tcp_t = np.array([r[0] for r in tcp_log]) / 1e9
    tcp = np.array([r[1] for r in tcp_log])
    T = np.array([r.t_ns for r in node.ticks_log]) / 1e9
    status = np.array([r.status for r in node.ticks_log])
    engaged = np.array([r.engaged for r in node.ticks_log])
    fig, ax = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    for k, name in enumerate("xyz"):
        a = ax[k]
        a.plot(tcp_t, tcp[:, k], label="TCP (measured in PyBullet)", lw=1.2)
        a.plot(ref_t, ref[:, k], label=f"target: true hand motion since engage x{cfg.scale:g}",
               lw=0.9)
        a.set_ylabel(f"{name} [m], world")
        lo, hi = a.get_ylim()
        a.fill_between(T, lo, hi, where=engaged, color="g", alpha=0.08, step="post")
        a.set_ylim(lo, hi)
    point = metrics["gesture_actions"].get("26s pointing", {})
    if point.get("spot_true"):  # where the TCP should hover after the pointing
        t0, t1 = script.GESTURE_PHASES["pointing"][0], script.GESTURE_PHASES["hello"][0]
        goal = list(point["spot_true"][:2]) + [point["spot_true"][2] + 0.15]
        for k in range(3):
            ax[k].hlines(goal[k], t0, t1, colors="r", linestyles="--", lw=1,
                         label="true pointed spot (+15 cm)" if k == 0 else None)
    ax[0].legend(loc="upper right", fontsize=8)
    ax[0].set_title(f"teleop (lockstep): RMS {metrics['tracking_rms_mm']} mm after "
                    f"{metrics['lag_ms']} ms lag; green = engaged")
    labels = [s.label for s in Status]
    ax[3].step(T, status, where="post", lw=0.8)
    ax[3].set_yticks(range(len(labels)), labels, fontsize=7)
    ax[3].set_xlabel("time [s]")
    for t0, event, _ in script.EVENTS:
        for a in ax:
            a.axvline(t0, color="k", lw=0.4, ls=":")
        ax[3].text(t0, len(labels) - 0.6, event, fontsize=7, rotation=90, va="top")
    fig.tight_layout()
    fig.savefig(out_dir / "teleop.png", dpi=90)
    plt.close(fig)


def report_md(metrics: dict, cfg: TeleopRunConfig) -> str:
    """A short human report."""
    lines = [f"# Teleop run ({metrics['mode']}, {cfg.duration_s:g} s, {cfg.resolution}, "
             f"{cfg.noise_mm:g} mm noise)", "",
             f"- tracking RMS: **{metrics['tracking_rms_mm']} mm** after a lag of "
             f"{metrics['lag_ms']} ms (TCP measured in PyBullet vs the true hand path, scaled "
             f"x{cfg.scale:g}, while engaged); by hand speed: {metrics['tracking_by_speed']}",
             f"- stop time (disengage to rest): {metrics['stop_time_ms']}",
             f"- limit violations: {metrics['limit_violations']}",
             f"- closest hand to the arm's surface: {metrics['min_hand_robot_distance_m']} m "
             f"(slow-down from 0.5 m, standstill at 0.15 m)",
             f"- perception per frame: {metrics['perception_ms']} ms", "",
             "| event | expected | recognised | acted |", "| --- | --- | --- | --- |"]
    for k, v in metrics["gesture_actions"].items():
        note = ""
        if "spot_error_m" in v:
            note = f" (TCP {v['spot_error_m'] * 100:.1f} cm from the true spot {v['spot_true']})"
        elif "home_error_m" in v:
            note = f" (TCP {v['home_error_m'] * 1000:.1f} mm from home)"
        lines.append(f"| {k} | {v['expected']} | {v['recognised']} | {v['acted']}{note} |")
    lines += ["", "![teleop](teleop.png)", ""]
    return "\n".join(lines)
