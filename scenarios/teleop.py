"""`gesturearm teleop`: a synthetic operator steers the simulated arm through the whole pipeline.

Lockstep (default): depth frame -> perception -> HandState (encoded and
validated by the controller's Inbox, as over Zenoh) -> controller node ->
PyBullet, on one simulated clock: a frame every 1/30 s, a control tick every
1 ms. Deterministic and as fast as the CPU allows. `--realtime` runs the
perception node and the controller node as two processes on the wall clock
over Zenoh and measures camera-to-joint-command latency (scenarios/teleop_rt.py).
"""

from __future__ import annotations

import json
import sys
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from bridge.errors import GesturearmError
from bridge.geometry import ray_plane
from bridge.messages import encode
from perception.gestures.arm_gestures import ArmGestures
from perception.pipeline import Perception
from perception.synthetic.noise import TofNoise
from perception.synthetic.scene import Camera, SceneConfig, SceneRenderer
from perception.synthetic.scripts import OPERATOR_X, default_operator
from robot.node import AliveChange, ControllerNode, ControllerNodeConfig
from robot.safety import Status
from robot.sim import SimWorld
from robot.teleop import TeleopConfig
from scenarios import teleop_script as script
from scenarios.report import limit_violations

POINT_TOLERANCE_M = 0.10  # [m] the TCP over the pointed spot: about a hand's width


@dataclass
class TeleopRunConfig:
    """Settings of a teleop run (all may come from a TOML file)."""

    duration_s: float = script.DURATION_S
    fps: float = 30.0
    resolution: str = "224x171"
    noise_mm: float = 5.0
    scale: float = 0.5  # TCP motion per hand motion (the arm's dexterous range is smaller than a reach)
    seed: int = 0
    filter_min_cutoff_hz: float = 1.0  # One Euro filter on the hand centre (0: off)
    filter_beta: float = 4.0
    hello_action: str = "home"  # or "acknowledge"
    engage_frames: int = 6  # open palms held ...
    engage_dwell_m: float = 0.03  # ... within this of their mean to engage (0: frame to frame only)

    def __post_init__(self) -> None:
        if self.hello_action not in ("home", "acknowledge"):
            raise GesturearmError(f"hello_action must be 'home' or 'acknowledge', got "
                                  f"{self.hello_action!r}")
        if self.filter_min_cutoff_hz < 0 or self.filter_beta < 0:
            raise GesturearmError("filter_min_cutoff_hz and filter_beta must be >= 0")

    @classmethod
    def from_toml(cls, path: Path) -> TeleopRunConfig:
        """Settings from a TOML file (keys: TeleopRunConfig fields)."""
        try:
            data = tomllib.loads(Path(path).read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise GesturearmError(f"cannot read teleop config {path}: {exc}") from exc
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise GesturearmError(f"{path}: unknown setting(s) {', '.join(unknown)}; "
                                  f"known: {', '.join(sorted(known))}")
        return cls(**data)


def run_lockstep(cfg: TeleopRunConfig, out_dir: Path, video: bool = False,
                 posture=None, five_state=None) -> dict:
    """One lockstep session; writes metrics.json, report.md and PNGs into out_dir."""
    from perception.training.defaults import (
        default_candidate_model,
        default_centre_model,
        default_five_state_model,
        default_posture_model,
    )

    out_dir.mkdir(parents=True, exist_ok=True)
    posture = posture or default_posture_model()
    five_state = five_state or default_five_state_model()
    centre = default_centre_model()
    ranker = default_candidate_model()
    camera = Camera.front(cfg.resolution, operator_x=OPERATOR_X)
    noise = TofNoise.at_mm(cfg.noise_mm)
    renderer = SceneRenderer(camera, SceneConfig(noise=noise))
    op = default_operator()
    rng = np.random.default_rng(cfg.seed)
    per = Perception(posture, centre=centre, ranker=ranker)
    gestures = ArmGestures(five_state)
    world = SimWorld()
    node = ControllerNode(ControllerNodeConfig(teleop=_teleop_config(cfg)),
                          world=world, connect=False)
    key = {s: node.keys.hand(s) for s in ("left", "right")}
    gkey = {s: node.keys.gesture(s) for s in ("left", "right")}
    frames_log, tcp_log = [], []
    writer = None
    n_frames = int(cfg.duration_s * cfg.fps)
    dt_ns = node.dt_ns
    t_ns = 0
    down = False
    try:
        for k in range(n_frames):
            t_frame = round(k * 1e9 / cfg.fps)
            while t_ns < t_frame:  # control ticks up to this frame's capture time
                node.advance(t_ns)
                tcp_log.append((t_ns, world.link_pose("tcp")[0]))
                t_ns += dt_ns
            t = t_frame / 1e9
            m = script.moment(t, op, camera)
            if m.phase == "perception_down":
                if not down:
                    node.deliver(AliveChange(False), t_frame)
                    down = True
                continue
            if down:  # perception restarts: a new node, seq from 1 again
                down = False
                per = Perception(posture, centre=centre, ranker=ranker)
                gestures = ArmGestures(five_state)
                node.deliver(AliveChange(True), t_frame)
            rf = renderer.render(op, m.pose, t_frame, rng)
            res = per.process(rf.frame)
            for msg in per.to_hand_states(res):
                got = node.hand_inbox.offer(key[msg.side], encode(msg))
                if got is not None:
                    node.deliver(got, t_frame)
            g = gestures.update(rf.frame, res.head_world,
                                {s: h.p_world if h.detected else None for s, h in res.hands.items()})
            for msg in gestures.messages(g, rf.frame.stamp_ns):
                got = node.gesture_inbox.offer(gkey[msg.side], encode(msg))
                if got is not None:
                    node.deliver(got, t_frame)
            right = res.hands["right"]
            truth = rf.hands["right"]
            spot = ray_plane(truth.centre, (truth.centre - truth.shoulder)
                             / np.linalg.norm(truth.centre - truth.shoulder), 0.0)
            frames_log.append({
                "t": t, "phase": m.phase, "posture_true": m.posture,
                "hand_true": rf.hands["right"].centre.tolist(), "in_view": bool(rf.in_view("right")),
                "detected": bool(right.detected), "hand_est": right.p_world.tolist(),
                "posture_est": right.posture, "engaged": node.policy.engaged,
                "gesture_est": g["right"].state, "gesture_raw": g["right"].raw_state,
                "spot_true": spot.tolist() if spot is not None and m.phase == "pointing" else None,
                "perception_ms": res.stage_ms["total"]})
            if video:
                writer = _video_frame(writer, out_dir / "teleop.mp4", rf.frame, res, world, cfg.fps,
                                      f"right arm: {g['right'].state}"
                                      + (" (ray)" if g["right"].ray is not None else "")
                                      + f" | {node.policy.reason}")
        for _ in range(500):  # half a second more to come to rest
            node.advance(t_ns)
            tcp_log.append((t_ns, world.link_pose("tcp")[0]))
            t_ns += dt_ns
    finally:
        if writer is not None:
            writer.release()
        world.close()
    metrics = teleop_metrics(node, frames_log, tcp_log, cfg)
    ref, ref_t = metrics.pop("_ref"), metrics.pop("_t")
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    _plots(out_dir, node, frames_log, tcp_log, metrics, cfg, ref, ref_t)
    (out_dir / "report.md").write_text(report_md(metrics, cfg))
    return metrics


def _teleop_config(cfg: TeleopRunConfig) -> TeleopConfig:
    return TeleopConfig(scale=cfg.scale, filter_min_cutoff_hz=cfg.filter_min_cutoff_hz,
                        filter_beta=cfg.filter_beta, hello_action=cfg.hello_action,
                        engage_frames=cfg.engage_frames, engage_dwell_m=cfg.engage_dwell_m)


def _video_frame(writer, path: Path, frame, res, world, fps, caption: str = ""):
    import cv2

    from perception.draw import draw_result

    left = draw_result(frame, res, 2)
    if caption:
        cv2.putText(left, caption, (6, left.shape[0] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (255, 255, 255), 1, cv2.LINE_AA)
    h = left.shape[0]
    rgb = world.render(width=int(h * 4 / 3), height=h) if hasattr(world, "render") else None
    right = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR) if rgb is not None else np.zeros_like(left)
    img = np.hstack([left, right])
    if writer is None:
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps,
                                 (img.shape[1], img.shape[0]))
    writer.write(img)
    return writer


# -- metrics --------------------------------------------------------------------------------
def teleop_metrics(node: ControllerNode, frames_log: list, tcp_log: list,
                   cfg: TeleopRunConfig) -> dict:
    """tracking_rms_mm, lag_ms, stop_time_ms, limit_violations, gesture_actions, statuses."""
    arm = node.arm
    ctl = node.config.controller
    Q = np.array(node.trajectory)[:, :7]
    T = np.array([r[0] for r in node.ticks_log]) / 1e9
    DQ = np.array([r[1] for r in node.ticks_log])
    DDQ = np.array([r[2] for r in node.ticks_log])
    status = np.array([r[3] for r in node.ticks_log])
    engaged = np.array([r[4] for r in node.ticks_log])
    lim = arm.limits
    violations = limit_violations(Q, DQ, DDQ, lim.q_min, lim.q_max, lim.v_max, ctl.a_max,
                                  ctl.j_max, ctl.dt_s)
    tcp_t = np.array([r[0] for r in tcp_log]) / 1e9
    tcp = np.array([r[1] for r in tcp_log])
    track = _tracking(frames_log, tcp_t, tcp, engaged, T, cfg.scale)
    stops = _stop_times(T, DQ, engaged)
    actions = _gesture_actions(frames_log, T, engaged, status, DQ, node, tcp_log)
    names = {int(s): s.label for s in Status}
    counts = {names[int(s)]: int(n) for s, n in zip(*np.unique(status, return_counts=True))}
    per_ms = [f["perception_ms"] for f in frames_log]
    speeds = _hand_speeds(frames_log)
    return {
        "mode": "lockstep", "duration_s": cfg.duration_s, "config": asdict(cfg),
        "tracking_rms_mm": track["rms_mm"], "lag_ms": track["lag_ms"],
        "_ref": track["_ref"], "_t": track["_t"],
        "tracking_by_speed": track["by_speed"], "hand_speed_max_m_s": round(float(speeds.max()), 3),
        "stop_time_ms": stops, "limit_violations": violations,
        "gesture_actions": actions, "status_ticks": counts,
        "perception_ms": {"p50": round(float(np.median(per_ms)), 2),
                          "p99": round(float(np.percentile(per_ms, 99)), 2)},
        "latency_ms": "measured in --realtime mode (separate processes over Zenoh)",
        "dropped_messages": dict(node.hand_inbox.dropped),
        "gesture_moves": sum(1 for mv in node.moves if mv[2] in ("pointing", "hello")),
        "min_hand_robot_distance_m": (round(float(node.min_hand_distance_m), 3)
                                      if np.isfinite(node.min_hand_distance_m) else None),
    }


def _hand_speeds(frames_log) -> np.ndarray:
    p = np.array([f["hand_true"] for f in frames_log])
    t = np.array([f["t"] for f in frames_log])
    if len(p) < 2:
        return np.zeros(1)
    return np.linalg.norm(np.diff(p, axis=0), axis=1) / np.maximum(np.diff(t), 1e-9)


def _tracking(frames_log, tcp_t, tcp, engaged, T, scale) -> dict:
    """TCP against the scaled true hand path while engaged, after the lag that aligns them."""
    ft = np.array([f["t"] for f in frames_log])
    hand = np.array([f["hand_true"] for f in frames_log])
    eng_f = np.interp(ft, T, engaged.astype(float)) > 0.5 if len(T) else np.zeros(len(ft), bool)
    # reference: TCP at engage + scale x (hand - hand at engage), per engaged segment
    ref = np.full_like(hand, np.nan)
    starts = np.nonzero(eng_f & ~np.r_[False, eng_f[:-1]])[0]
    for s in starts:
        e = s
        while e < len(eng_f) and eng_f[e]:
            e += 1
        tcp0 = np.array([np.interp(ft[s], tcp_t, tcp[:, k]) for k in range(3)])
        ref[s:e] = tcp0 + scale * (hand[s:e] - hand[s])
    ok = np.all(np.isfinite(ref), axis=1)
    # skip the first 0.3 s of each segment (the arm starts from rest)
    for s in starts:
        ok[s:s + 9] = False
    speeds = np.r_[0.0, _hand_speeds(frames_log)]
    best = (np.inf, 0)
    for lag_ms in range(0, 301, 5):
        tt = ft[ok] + lag_ms / 1000
        actual = np.stack([np.interp(tt, tcp_t, tcp[:, k]) for k in range(3)], 1)
        rms = float(np.sqrt(np.mean(np.sum((actual - ref[ok]) ** 2, axis=1)))) if np.any(ok) else np.nan
        if rms < best[0]:
            best = (rms, lag_ms)
    tt = ft[ok] + best[1] / 1000
    actual = np.stack([np.interp(tt, tcp_t, tcp[:, k]) for k in range(3)], 1)
    err = np.linalg.norm(actual - ref[ok], axis=1) if np.any(ok) else np.zeros(0)
    by_speed = {}
    for lo, hi in ((0.0, 0.2), (0.2, 0.5), (0.5, 10.0), (0.0, 0.5)):
        sel = (speeds[ok] >= lo) & (speeds[ok] < hi)
        if np.any(sel):
            name = "up to 0.5 m/s" if (lo, hi) == (0.0, 0.5) else f"{lo}-{hi if hi < 10 else 'inf'} m/s"
            by_speed[name] = {
                "rms_mm": round(float(np.sqrt(np.mean(err[sel] ** 2)) * 1e3), 2), "frames": int(sel.sum())}
    return {"rms_mm": round(best[0] * 1e3, 2) if np.isfinite(best[0]) else None,
            "lag_ms": best[1], "by_speed": by_speed, "_ref": ref, "_t": ft}


def _stop_times(T, DQ, engaged) -> dict:
    """From each disengage (fist, stale, lost) to rest (every |dq| < 1e-3 rad/s)."""
    out = []
    speed = np.abs(DQ).max(axis=1)
    ends = np.nonzero(~engaged & np.r_[False, engaged[:-1]])[0]
    for i in ends:
        rest = np.nonzero(speed[i:] < 1e-3)[0]
        if len(rest):
            out.append((T[i + rest[0]] - T[i]) * 1e3)
    if not out:
        return {"p50": None, "max": None, "n": 0}
    return {"p50": round(float(np.median(out)), 1), "max": round(float(np.max(out)), 1), "n": len(out)}


def _gesture_actions(frames_log, T, engaged, status, DQ, node=None, tcp_log=None) -> dict:
    """For each scripted event: was it recognised (by perception) and acted on (by the arm)?

    Pointing: recognised = the share of the stroke's frames perception labelled pointing;
    acted = the arm moved for it and rests above the true spot (where the true shoulder ->
    hand ray meets the table), `spot_error_m` = horizontal distance TCP - true spot.
    Hello: recognised likewise; acted = the arm went home and rests there (within 1 cm).
    """
    ft = np.array([f["t"] for f in frames_log])
    out = {}
    for i, (t0, event, reaction) in enumerate(script.EVENTS):
        t1 = script.EVENTS[i + 1][0] if i + 1 < len(script.EVENTS) else script.DURATION_S
        sel = (T >= t0) & (T < t1)
        fsel = (ft >= t0) & (ft < t1)
        row = {"expected": reaction}
        if event in ("pointing", "hello"):
            s0, s1 = script.GESTURE_PHASES[event]
            stroke = [f for f in frames_log if s0 <= f["t"] < s1]
            recog = float(np.mean([f["gesture_est"] == event for f in stroke])) if stroke else 0.0
            row.update(_gesture_result(event, t0, t1, stroke, node, tcp_log))
        elif event in ("palm", "fist"):
            recog = float(np.mean([f["posture_est"] == event for f, s in zip(frames_log, fsel)
                                   if s and f["detected"] and f["in_view"]
                                   and f["posture_true"] == event] or [0.0]))
        elif event == "hand_lost":
            lost = [not f["detected"] for f, s in zip(frames_log, fsel) if s and not f["in_view"]]
            recog = float(np.mean(lost)) if lost else 0.0
        else:
            recog = 1.0  # the restart is a fact, not a recognition
        if reaction == "engage":
            acted = bool(np.any(engaged[sel]))
        elif reaction in ("point", "home"):
            acted = row.pop("_acted")
        else:  # stop / hold: disengaged and at rest before the next event
            tail = sel & (T > t0 + 1.0) if t1 - t0 > 1.2 else sel & (T > t1 - 0.1)
            acted = bool(np.any(sel) and not engaged[sel][-1]
                         and np.abs(DQ[tail]).max() < 1e-3 if np.any(tail) else False)
        row.update(recognised=round(recog, 3), acted=acted)
        out[f"{t0:g}s {event}"] = row
    return out


def _gesture_result(event, t0, t1, stroke, node, tcp_log) -> dict:
    """Did the arm act on a pointing / hello between t0 and t1, and where did it end?"""
    if node is None or not tcp_log:
        return {"_acted": False}
    moves = [m for m in node.moves if t0 * 1e9 <= m[0] < t1 * 1e9 and m[2] == event]
    t_end = round((t1 - 0.05) * 1e9)
    i = min(np.searchsorted([r[0] for r in tcp_log], t_end), len(tcp_log) - 1)
    tcp = np.asarray(tcp_log[i][1])
    res = {"moves": len(moves), "tcp_end": np.round(tcp, 3).tolist()}
    if event == "pointing":
        spots = np.array([f["spot_true"] for f in stroke if f["spot_true"] is not None])
        if not len(spots):
            return {**res, "_acted": False}
        spot = np.median(spots, axis=0)
        err = float(np.linalg.norm(tcp[:2] - spot[:2]))
        res.update(spot_true=np.round(spot, 3).tolist(), spot_error_m=round(err, 3),
                   goal=np.round(moves[0][3], 3).tolist() if moves else None,
                   clamped=bool(moves[0][4]) if moves else None)
        res["_acted"] = bool(moves) and err <= POINT_TOLERANCE_M
    else:
        home = node.arm.fk(node.arm.q_home()).translation
        res["home_error_m"] = round(float(np.linalg.norm(tcp - home)), 4)
        res["_acted"] = bool(moves) and res["home_error_m"] <= 0.01
    return res


# -- outputs ------------------------------------------------------------------------------
def _plots(out_dir: Path, node, frames_log, tcp_log, metrics, cfg, ref, ref_t) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tcp_t = np.array([r[0] for r in tcp_log]) / 1e9
    tcp = np.array([r[1] for r in tcp_log])
    T = np.array([r[0] for r in node.ticks_log]) / 1e9
    status = np.array([r[3] for r in node.ticks_log])
    engaged = np.array([r[4] for r in node.ticks_log])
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


def main_lockstep(args) -> int:
    """`gesturearm teleop` in lockstep: run, write the report, return the exit code."""
    cfg = TeleopRunConfig.from_toml(Path(args.config)) if args.config else TeleopRunConfig()
    if args.duration:
        cfg.duration_s = float(args.duration)
    out = Path(args.out)
    m = run_lockstep(cfg, out, video=args.video)
    print(json.dumps({k: m[k] for k in ("tracking_rms_mm", "lag_ms", "stop_time_ms",
                                        "limit_violations")}, indent=1))
    print(f"wrote {out}/metrics.json, report.md, teleop.png" + (", teleop.mp4" if args.video else ""),
          file=sys.stderr)
    bad = sum(m["limit_violations"].values())
    return 0 if bad == 0 else 1
