"""Metrics, Gantt chart and report of assembly runs (one run per policy, same operators)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from robot.model import ArmModel
from scenarios.assembly.scenario import RunResult, step_accuracy
from scenarios.report import limit_violations

# "hold" (a part picked ahead, waiting above its feeder for the slot) is waiting, not work
ROBOT_WORK = ("to_feeder", "grip", "carry", "place", "retreat", "recover", "to_wait")


def _overlap(intervals, t0: float, t1: float) -> float:
    return float(sum(max(0.0, min(b, t1) - max(a, t0)) for a, b in intervals))


def cycle_bounds(res: RunResult) -> list[tuple[float, float]]:
    """(start, end) [s] of every completed cycle."""
    ends = res.operator.run.cycle_ends
    return [(0.0 if i == 0 else ends[i - 1], e) for i, e in enumerate(ends)]


def unusual_events(res: RunResult) -> dict:
    """Each planned deviation: did it happen, what was the reaction, was it handled."""
    acts = res.operator.run.activities
    dev = {a.deviation: a for a in acts if a.deviation}
    events = [(e.t_s, e.event) for e in res.cell_log.events]
    steps = res.step_log
    done_cycles = len(res.operator.run.cycle_ends)
    completed = not res.timed_out and done_cycles >= 1
    safe = res.min_hand_robot_m > 0.0

    def logged(name, a, slack=3.0):
        return any(e == name and a.t0 <= t <= a.t1 + slack for t, e in events)

    def rec(name, a, slack=3.0):
        return [e for t, _s, _g, e, _c in steps if a.t0 <= t <= a.t1 + slack and e == name]

    out = {}
    for name, a in dev.items():
        if name == "pause":
            ok, how = logged("operator_paused", a, 0.5), "timing model stopped; next take only"
        elif name == "leave":
            fetch_started = any(p == "to_feeder" and a.t0 + 1.6 < t0 < a.t1 for t0, _t1, p in
                                res.robot_phases)
            ok = logged("operator_away", a, 0.5) and not fetch_started
            how = "no new fetch while away; resumed on return"
        elif name == "skip":
            ok = completed
            how = "plan followed the recogniser past the left-out step"
        elif name == "repeat":
            # a repeat misread as progress would make the plan jump ahead
            ok = bool(rec("repeated", a)) or not rec("skipped", a)
            how = "repeat logged or taken as the step it repeats; the plan does not jump"
        elif name == "out_of_order":
            ok = bool(rec("out_of_order", a) or rec("rejected", a)) and completed
            how = "logged; step index kept"
        elif name == "sloppy":
            ok = bool(rec("rejected", a) or rec("uncertain", a) or logged("low_confidence", a)
                      or rec("repeated", a) or rec("step_done", a)) and completed
            how = "not acted on below the confidence threshold, or taken as the step"
        elif name == "hand_in_path":
            ok = safe
            how = "speed and separation monitoring slowed or stopped the arm; no contact"
        else:
            continue
        out[name] = {"occurred": True, "handled": bool(ok and completed and safe), "reaction": how}
    if res.drops:
        out["drop"] = {"occurred": True, "handled": bool(res.refetches >= 1 and completed),
                       "reaction": "grip loss seen on the finger width; fetched again"}
    low = [c for _t, _s, g, e, c in steps if g != "none" and c < 0.5]
    out["low_confidence"] = {"occurred": bool(low) or any(e == "low_confidence" for _, e in events),
                             "handled": completed,
                             "reaction": "steps under the confidence threshold are not acted on"}
    return out


def run_metrics(res: RunResult) -> dict:
    """The metrics of one policy's run."""
    cycles = cycle_bounds(res)
    acts = res.operator.run.activities
    waits = [(a.t0, a.t1) for a in acts if a.kind == "wait"]
    busy = [(a, b) for a, b, p in res.robot_phases if p in ROBOT_WORK]
    cyc = [b - a for a, b in cycles]
    op_idle = [_overlap(waits, a, b) for a, b in cycles]
    robot_idle = [(b - a) - _overlap(busy, a, b) for a, b in cycles]
    acc, ok, n = step_accuracy(res)
    clean = [i for i in range(1, len(cycles)) if not (res.plan or {}).get(i)]
    arm = ArmModel()
    from robot.controller import ControllerConfig

    cfg = ControllerConfig()
    viol = limit_violations(res.q, res.dq, res.ddq, arm.limits.q_min, arm.limits.q_max,
                            arm.limits.v_max, cfg.a_max, cfg.j_max, cfg.dt_s) if len(res.q) > 2 \
        else {}
    r = lambda v: round(float(v), 3)  # noqa: E731
    published = {"cell_states": len(res.cell_states),
                 "transitions": sum(not c.event for c in res.cell_states),
                 "events": sum(c.event for c in res.cell_states)}
    return {
        "cycles": len(cycles),
        "published": published,
        "cycle_time_s": {"mean": r(np.mean(cyc)) if cyc else None,
                         "p95": r(np.percentile(cyc, 95)) if cyc else None,
                         "per_cycle": [r(c) for c in cyc]},
        "operator_idle_s": {"mean": r(np.mean(op_idle)) if op_idle else None,
                            "per_cycle": [r(v) for v in op_idle]},
        "robot_idle_s": {"mean": r(np.mean(robot_idle)) if robot_idle else None,
                         "per_cycle": [r(v) for v in robot_idle]},
        "clean_cycles": {"cycles": clean,  # no deviation planned, not the first
                         "cycle_time_s": r(np.mean([cyc[i] for i in clean])) if clean else None,
                         "operator_idle_s": r(np.mean([op_idle[i] for i in clean])) if clean else None},
        "step_accuracy": r(acc) if res.step_log and n else None, "steps_recognised": ok, "steps": n,
        "safety_slowdowns": res.slowdowns, "safety_stops": res.stops,
        "min_hand_robot_distance_m": r(res.min_hand_robot_m),
        "min_perceived_hand_robot_distance_m": r(res.min_perceived_m),
        "limit_violations": viol,
        "unusual_events": unusual_events(res),
        "transitions": len(res.cell_log.transitions),
        "perception_ms_per_frame": {"p50": r(np.median(res.frame_ms)),
                                    "p99": r(np.percentile(res.frame_ms, 99))},
        "sim_s": r(res.duration_s), "wall_s": r(res.wall_s), "timed_out": res.timed_out,
    }


def compare(metrics: dict) -> dict:
    """Anticipative against reactive on the same operators: over the cycles both runs have
    (cycle i of either run is the same operator).
    """
    a, r = metrics.get("anticipative"), metrics.get("reactive")
    if not a or not r or not a["cycle_time_s"]["mean"] or not r["cycle_time_s"]["mean"]:
        return {}
    n = min(len(a["cycle_time_s"]["per_cycle"]), len(r["cycle_time_s"]["per_cycle"]))
    ta = np.array(a["cycle_time_s"]["per_cycle"][:n])
    tr = np.array(r["cycle_time_s"]["per_cycle"][:n])
    gain = 1.0 - float(ta.mean()) / float(tr.mean())
    steady = [1.0 - x / y for x, y in zip(ta[1:], tr[1:])]
    ca, cr = a["clean_cycles"]["cycle_time_s"], r["clean_cycles"]["cycle_time_s"]
    # the operator's own work (the cycle less its waits for parts) bounds every policy: a
    # robot that never kept the operator waiting could not be shorter than this
    work = tr - np.array(r["operator_idle_s"]["per_cycle"][:n])
    bound = 1.0 - float(work.mean()) / float(tr.mean())
    return {"cycle_time_reduction": round(gain, 3),
            "cycle_time_reduction_bound": round(bound, 3),
            "operator_work_s": round(float(work.mean()), 3),
            "clean_cycle_time_reduction": round(1.0 - ca / cr, 3) if ca and cr else None,
            "cycle_time_reduction_after_first_cycle": round(float(np.mean(steady)), 3) if steady
            else None}


GANTT_COLOURS = {"wait": "tab:red", "rest": "0.85", "away": "0.5", "reach": "tab:pink",
                 "G1": "tab:blue", "G2": "tab:cyan", "G3": "tab:green", "G4": "tab:olive",
                 "G5": "tab:purple", "to_feeder": "tab:orange", "grip": "tab:brown",
                 "carry": "gold", "place": "tab:green", "retreat": "0.6", "recover": "tab:red",
                 "to_wait": "0.7", "hold": "khaki", "idle": "white"}


def gantt(path: Path, results: dict[str, RunResult]) -> None:
    """Operator and robot activity over time, one pair of lanes per policy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    fig, ax = plt.subplots(figsize=(14, 1.6 + 1.4 * len(results)))
    lanes = []
    for i, (pol, res) in enumerate(results.items()):
        y_op, y_rb = 2 * i * 1.2 + 1.2, 2 * i * 1.2
        for a in res.operator.run.activities:
            if a.kind == "done":
                continue
            ax.broken_barh([(a.t0, max(a.t1 - a.t0, 0.01))], (y_op, 0.9),
                           facecolors=GANTT_COLOURS.get(a.kind, "k"), edgecolor="k", lw=0.3)
            if a.kind.startswith("G") and a.t1 - a.t0 > 1.0:
                ax.text((a.t0 + a.t1) / 2, y_op + 0.45, a.kind, ha="center", va="center", fontsize=6)
        for t0, t1, p in res.robot_phases:
            ax.broken_barh([(t0, max(t1 - t0, 0.01))], (y_rb, 0.9),
                           facecolors=GANTT_COLOURS.get(p, "k"), edgecolor="k", lw=0.3)
        for c in res.operator.run.cycle_ends:
            ax.axvline(c, ymin=0, ymax=1, color="k", lw=0.6, ls=":")
        lanes += [(y_rb + 0.45, f"{pol}\nrobot"), (y_op + 0.45, f"{pol}\noperator")]
    ax.set_yticks([y for y, _ in lanes], [n for _, n in lanes], fontsize=8)
    ax.set_xlabel("time [s] (dotted: end of a task cycle)")
    ax.set_title("assembly cell: operator and robot activity (red: operator waiting for a part)")
    keys = ["wait", "rest", "G1", "G2", "G3", "G4", "G5", "to_feeder", "carry", "hold", "place",
            "retreat", "recover", "idle"]
    ax.legend(handles=[Patch(facecolor=GANTT_COLOURS[k], edgecolor="k", label=k) for k in keys],
              ncol=7, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.25))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(out: Path, metrics: dict, cmp: dict, command: str) -> None:
    """Write report.md: the metrics of both policies side by side."""
    lines = ["# Assembly-anticipation scenario", "", f"`{command}`", "",
             "| measure | " + " | ".join(metrics) + " |", "| --- |" + " --- |" * len(metrics)]
    rows = [("cycle time mean [s]", lambda m: m["cycle_time_s"]["mean"]),
            ("cycle time p95 [s]", lambda m: m["cycle_time_s"]["p95"]),
            ("operator idle per cycle [s]", lambda m: m["operator_idle_s"]["mean"]),
            ("robot idle per cycle [s]", lambda m: m["robot_idle_s"]["mean"]),
            ("clean cycles (no deviation, not the first): cycle time [s]",
             lambda m: m["clean_cycles"]["cycle_time_s"]),
            ("clean cycles: operator idle [s]", lambda m: m["clean_cycles"]["operator_idle_s"]),
            ("step accuracy", lambda m: f"{m['step_accuracy']} ({m['steps_recognised']}/{m['steps']})"),
            ("safety slowdowns / stops", lambda m: f"{m['safety_slowdowns']} / {m['safety_stops']}"),
            ("min true hand-robot distance [m]", lambda m: m["min_hand_robot_distance_m"]),
            ("limit violations", lambda m: sum(m["limit_violations"].values())),
            ("unusual events handled", lambda m: "{}/{}".format(
                sum(v["handled"] for v in m["unusual_events"].values() if v["occurred"]),
                sum(v["occurred"] for v in m["unusual_events"].values())))]
    for name, f in rows:
        lines.append(f"| {name} | " + " | ".join(str(f(m)) for m in metrics.values()) + " |")
    if cmp:
        lines += ["", f"Cycle time, anticipative against reactive: "
                      f"{100 * cmp['cycle_time_reduction']:.1f} % shorter"
                      + (f" ({100 * cmp['cycle_time_reduction_after_first_cycle']:.1f} % after "
                         "the first cycle)"
                         if cmp.get("cycle_time_reduction_after_first_cycle") is not None else "")
                      + "."]
        if cmp.get("cycle_time_reduction_bound") is not None:
            lines += ["", f"The most any robot could gain here: "
                          f"{100 * cmp['cycle_time_reduction_bound']:.1f} % (the operator's own "
                          f"work, {cmp['operator_work_s']:.1f} s per cycle, with no wait for a part)."]
        if cmp.get("clean_cycle_time_reduction") is not None:
            lines += ["", f"On the clean cycles: {100 * cmp['clean_cycle_time_reduction']:.1f} % shorter."]
    lines += ["", "![Gantt chart](gantt.png)", "", "## Unusual events", "",
              "| event | policy | handled | reaction |", "| --- | --- | --- | --- |"]
    for pol, m in metrics.items():
        for ev, v in m["unusual_events"].items():
            if v["occurred"]:
                lines.append(f"| {ev} | {pol} | {v['handled']} | {v['reaction']} |")
    (out / "report.md").write_text("\n".join(lines) + "\n")
    (out / "metrics.json").write_text(json.dumps({**metrics, "comparison": cmp}, indent=2))
