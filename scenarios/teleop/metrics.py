"""What a teleop run measured: tracking error and lag, stop times, gestures acted on,
limit violations, perception time.
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from robot.node import ControllerNode
from robot.safety import Status
from scenarios.report import limit_violations
from scenarios.teleop import script
from scenarios.teleop.config import POINT_TOLERANCE_M, TeleopRunConfig


def teleop_metrics(node: ControllerNode, frames_log: list, tcp_log: list,
                   cfg: TeleopRunConfig) -> dict:
    """tracking_rms_mm, lag_ms, stop_time_ms, limit_violations, gesture_actions, statuses."""
    arm = node.arm
    ctl = node.config.controller
    Q = np.array(node.trajectory)[:, :7]
    T = np.array([r.t_ns for r in node.ticks_log]) / 1e9
    DQ = np.array([r.dq for r in node.ticks_log])
    DDQ = np.array([r.ddq for r in node.ticks_log])
    status = np.array([r.status for r in node.ticks_log])
    engaged = np.array([r.engaged for r in node.ticks_log])
    lim = arm.limits
    violations = limit_violations(Q, DQ, DDQ, lim.q_min, lim.q_max, lim.v_max, ctl.a_max,
                                  ctl.j_max, ctl.dt_s)
    tcp_t = np.array([r[0] for r in tcp_log]) / 1e9
    tcp = np.array([r[1] for r in tcp_log])
    track = _tracking(frames_log, tcp_t, tcp, engaged, T, cfg.scale)
    stops = stop_times(T, DQ, engaged)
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
        "gesture_moves": sum(1 for mv in node.moves if mv.reason in ("pointing", "hello")),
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


def stop_times(T, DQ, engaged) -> dict:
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
    moves = [m for m in node.moves if t0 * 1e9 <= m.t_ns < t1 * 1e9 and m.reason == event]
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
                   goal=np.round(moves[0].goal, 3).tolist() if moves else None,
                   clamped=bool(moves[0].clamped) if moves else None)
        res["_acted"] = bool(moves) and err <= POINT_TOLERANCE_M
    else:
        home = node.arm.fk(node.arm.q_home()).translation
        res["home_error_m"] = round(float(np.linalg.norm(tcp - home)), 4)
        res["_acted"] = bool(moves) and res["home_error_m"] <= 0.01
    return res


# -- outputs ------------------------------------------------------------------------------
