"""The assembly scenario end to end: rendered top-view depth -> tracker -> recogniser ->
bridge codec -> state machine -> fetches on the simulated arm, with every unusual event.

Truth comes from the synthetic operator (what it really did and when, where its
hands really were) and from PyBullet (where the parts really are), never from
the recogniser or the state machine under test.
"""

from __future__ import annotations

import pytest

from scenarios.assembly import AssemblyConfig, run, step_accuracy


@pytest.fixture(scope="module")
def runs(assembly_model):
    """One task cycle from depth with every deviation planned in it (anticipative: the
    reactive policy meets the same events on the robot side, compared in truth mode below;
    a depth run costs ~70 s on 2 cores)."""
    return {"anticipative": run(AssemblyConfig(cycles=1, policy="anticipative", deviations=True),
                                assembly_model)}


def test_the_cycle_ends_with_every_part_delivered_and_no_contact(runs):
    from scenarios.assembly_report import run_metrics

    for pol, res in runs.items():
        assert not res.timed_out, pol
        assert len(res.operator.run.cycle_ends) == 1, pol
        # the operator took the three parts of the cycle (the take happens only when
        # PyBullet has the part resting on its tray)
        takes = [a for a in res.operator.run.activities if a.kind in ("G1", "G2") and not a.deviation]
        assert len(takes) == 3, pol
        assert res.min_hand_robot_m > 0.0, f"{pol}: a true hand touched the arm"
        m = run_metrics(res)
        assert sum(m["limit_violations"].values()) == 0, (pol, m["limit_violations"])


def test_steps_are_recognised_from_depth(runs):
    """Eight deviations packed in one cycle make it the hardest case (whole clean task
    streams are measured by `eval gestures`); the recogniser must still end the cycle."""
    for pol, res in runs.items():
        acc, ok, n = step_accuracy(res)
        assert n >= 7, pol  # the skipped step is not a step the operator did
        assert acc >= 0.5, (pol, ok, n, res.step_log)
        assert any(s == 0 and g == "G5" and e == "step_done" for _t, s, g, e, _c in res.step_log)


def test_every_unusual_event_is_handled(runs):
    """Through the whole chain. The cell's own reaction to each event the recogniser reports
    is tested in test_assembly_cell; here a gesture deviation the recogniser misreads (its
    G3/G4 confusion, README) may go unhandled once, and only with the cycle still ending,
    every part delivered and no contact (the other tests of this module)."""
    from scenarios.assembly_report import unusual_events

    recogniser_level = ("repeat", "out_of_order", "sloppy")
    for pol, res in runs.items():
        ev = unusual_events(res)
        missed = []
        for name in ("pause", "leave", "skip", "repeat", "out_of_order", "sloppy",
                     "hand_in_path", "drop"):
            assert name in ev, (pol, name, sorted(ev))
            if not ev[name]["handled"]:
                assert name in recogniser_level, (pol, name, ev[name], res.cell_log.events)
                missed.append(name)
        assert len(missed) <= 1, (pol, missed, res.step_log)


def test_the_dropped_part_is_fetched_again(runs):
    for pol, res in runs.items():
        assert res.drops and res.refetches >= 1, pol


@pytest.fixture(scope="module")
def clean_runs():
    """The robot side alone (the operator's own time line as AssemblyStep): two clean
    cycles of the same operator for each policy."""
    return {p: run(AssemblyConfig(cycles=2, policy=p, deviations=False, perception="truth"),
                   None) for p in ("anticipative", "reactive")}


def test_anticipation_shortens_the_cycle_on_the_same_operator(clean_runs):
    """The anticipative robot has the parts ready while the reactive one waits to be asked.
    Both meet the same operator: its own work (the cycle less its waits) is the same, and
    no policy can beat the bound that work sets."""
    from scenarios.assembly_report import compare, run_metrics

    m = {p: run_metrics(res) for p, res in clean_runs.items()}
    a, r = m["anticipative"], m["reactive"]
    assert not a["timed_out"] and not r["timed_out"]
    assert a["operator_idle_s"]["mean"] < r["operator_idle_s"]["mean"] - 1.0
    assert a["cycle_time_s"]["mean"] < r["cycle_time_s"]["mean"] - 1.0
    assert sum(a["limit_violations"].values()) == 0 and a["min_hand_robot_distance_m"] > 0
    work = {p: v["cycle_time_s"]["mean"] - v["operator_idle_s"]["mean"] for p, v in m.items()}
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
