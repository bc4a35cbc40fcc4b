"""The assembly cell's two policies on the robot side alone: the synthetic operator's own
time line is the AssemblyStep stream (no perception), PyBullet holds the parts.

Truth: the operator's script (when it worked, when it waited for a part) and the arm's
commanded joints; a separate module from the depth run, so the two long fixtures build on
different cores.
"""

from __future__ import annotations

import pytest

from scenarios.assembly.scenario import AssemblyConfig, run


@pytest.fixture(scope="module")
def clean_runs():
    """Clean cycles of the same operators: two anticipative (the second cycle's part comes
    while the first cycle's hose goes into the box), one reactive (compared on the first
    cycle, the one both runs have: ~50 s a cycle on this machine), whose cell gets its
    HandStates and AssemblySteps over Zenoh on loopback (`transport="zenoh"`)."""
    return {"anticipative": run(AssemblyConfig(cycles=2, policy="anticipative",
                                               deviations=False, perception="truth"), None),
            "reactive": run(AssemblyConfig(cycles=1, policy="reactive", deviations=False,
                                           perception="truth", transport="zenoh"), None)}


def test_anticipation_shortens_the_cycle_on_the_same_operator(clean_runs):
    """The anticipative robot has the parts ready while the reactive one waits to be asked.
    Both meet the same operator: its own work (the cycle less its waits) is the same, and
    no policy can beat the bound that work sets."""
    from scenarios.assembly.report import compare, run_metrics

    m = {p: run_metrics(res) for p, res in clean_runs.items()}
    a, r = m["anticipative"], m["reactive"]
    assert not a["timed_out"] and not r["timed_out"]
    first = {p: (v["cycle_time_s"]["per_cycle"][0], v["operator_idle_s"]["per_cycle"][0])
             for p, v in m.items()}
    assert first["anticipative"][1] < first["reactive"][1] - 1.0
    assert first["anticipative"][0] < first["reactive"][0] - 1.0
    assert sum(a["limit_violations"].values()) == 0 and a["min_hand_robot_distance_m"] > 0
    work = {p: cyc - idle for p, (cyc, idle) in first.items()}
    assert work["anticipative"] == pytest.approx(work["reactive"], abs=0.3), work
    cmp = compare(m)
    assert 0 < cmp["cycle_time_reduction"] <= cmp["cycle_time_reduction_bound"] + 0.01, cmp


def test_the_arm_keeps_off_the_tray_the_box_sweep_passes_while_the_operator_uses_it(clean_runs):
    """The box lies beyond the left tray: the hose's way into it (G5) passes where the arm
    puts the next cycle's second part. Two clean cycles, the robot side alone: wherever the
    arm really is (forward kinematics of its commanded joints, every tick) while the
    operator's own time line says G5, its TCP stays away from that tray; the part still
    comes in time for the next cycle."""
    import numpy as np

    from robot.handover import HandoverGeometry
    from robot.model import ArmModel

    res = clean_runs["anticipative"]
    assert not res.timed_out and len(res.operator.run.cycle_ends) == 2
    arm, dt = ArmModel(), 0.001
    tray = np.array(HandoverGeometry.default().slots["left"][:2])
    sweeps = [a for a in res.operator.run.activities if a.kind == "G5"]
    assert len(sweeps) == 2
    for a in sweeps:
        ticks = range(int(a.t0 / dt), min(int(a.t1 / dt), len(res.q)), 20)
        d = min(np.linalg.norm(arm.fk(res.q[i]).translation[:2] - tray) for i in ticks)
        assert d > 0.1, (a, d)  # never over the 0.14 m tray (without the rule: 0.077 m)
    # the second cycle's G2 did not wait long for its part (held back during the sweep)
    waits = [a.t1 - a.t0 for a in res.operator.run.activities if a.kind == "wait" and a.cycle == 1]
    assert sum(waits) < 1.5, waits
    assert res.min_hand_robot_m > 0.05


def test_policies_are_compared_on_the_cycles_both_runs_have():
    """Cycle i is the same operator in either run; a longer run's extra cycles (another
    operator) do not enter the comparison."""
    from scenarios.assembly.report import compare

    def metrics(cycles, idle):
        return {"cycle_time_s": {"mean": sum(cycles) / len(cycles), "per_cycle": cycles},
                "operator_idle_s": {"mean": sum(idle) / len(idle), "per_cycle": idle},
                "clean_cycles": {"cycle_time_s": None}}

    cmp = compare({"anticipative": metrics([24.0, 40.0], [0.0, 0.0]),
                   "reactive": metrics([30.0], [5.0])})
    assert cmp["cycle_time_reduction"] == pytest.approx(1 - 24 / 30, abs=1e-3)
    assert cmp["cycle_time_reduction_bound"] == pytest.approx(5 / 30, abs=1e-3)
    assert cmp["operator_work_s"] == pytest.approx(25.0)
