"""The assembly scenario end to end: rendered top-view depth -> tracker -> recogniser ->
bridge codec -> state machine -> fetches on the simulated arm, with every unusual event.

Truth comes from the synthetic operator (what it really did and when, where its
hands really were) and from PyBullet (where the parts really are), never from
the recogniser or the state machine under test.
"""

from __future__ import annotations

import pytest

from scenarios.assembly.scenario import AssemblyConfig, run, step_accuracy


@pytest.fixture(scope="module")
def runs(assembly_model):
    """One task cycle from depth with every deviation planned in it (anticipative: the
    reactive policy meets the same events on the robot side, compared in truth mode in
    test_assembly_policies; a depth run costs ~70 s on 2 cores)."""
    return {"anticipative": run(AssemblyConfig(cycles=1, policy="anticipative", deviations=True),
                                assembly_model)}


def test_the_cycle_ends_with_every_part_delivered_and_no_contact(runs):
    from scenarios.assembly.report import run_metrics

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
    from scenarios.assembly.report import unusual_events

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
