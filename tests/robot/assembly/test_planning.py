"""The assembly state machine's plan: which part first, and when a tray is open.

The cell is fed bridge messages as they would arrive from the top-view
perception; the expected decisions follow from the task (which step takes
which part) and the timing rules in robot/assembly/, not from recorded runs.
"""

from __future__ import annotations

import numpy as np

from bridge.messages import ASSEMBLY_TASK
from robot.assembly import AssemblyCell, CellConfig, Job
from robot.assembly.planning import open_at, sweep_windows
from tests.robot.assembly.feed import hand, step


def _cell_after_c3_placed(step_s, sweeps=None):
    """Cycle 0, the operator at step 3 (G4); c3 (step 4) lies in the right slot, c2 of
    cycle 0 was taken; next: c3's take, then c1 and c2 of cycle 1. `sweeps`: the config's
    (default: none, the trays only closed by takes)."""
    cell = AssemblyCell(CellConfig(policy="anticipative", step_s=step_s, fetch_s=5.0,
                                   margin_s=1.0, sweeps=sweeps or {}))
    for k in range(4):  # this operator's steps take step_s each
        step(cell, k * step_s, k, ASSEMBLY_TASK[k])
    cell.stage(Job("c3", "right", 4, 0), 3 * step_s)
    for k in (0, 1):
        cell.done_jobs.add((0, k))
    return cell, 3 * step_s + 0.5


def test_next_part_is_picked_ahead_when_its_slot_frees_before_the_other_is_needed():
    # c1 (right, cycle 1) is needed before c2 (left): holding c1 until c3 is taken and then
    # placing it beats fetching c2 first and c1 too late
    cell, now = _cell_after_c3_placed(step_s=2.0)
    assert cell.decide(now, robot_busy=False) == Job("c1", "right", 0, 1)


def test_a_part_whose_tray_a_sweep_will_close_goes_first():
    # the same operator, but the box sweep (G5) closes the left tray from 6 s to 10 s:
    # c1 held first would put c2 there only after the sweep (12.25 s, needed at 11 s);
    # c2 first is placed at 5 s and c1 at 10 s (needed at 9 s): less late
    cell, now = _cell_after_c3_placed(step_s=2.0, sweeps={"G5": ("left",)})
    assert sweep_windows(cell, "left", cell.upcoming_steps(3)) == [(6.0, 10.0)]
    assert cell.decide(now, robot_busy=False) == Job("c2", "left", 1, 1)


def test_the_other_claws_part_comes_first_when_the_slot_stays_busy_for_long():
    # a slow operator: c3 is taken only in ~10 s; fetching c2 first loses nothing
    cell, now = _cell_after_c3_placed(step_s=10.0)
    assert cell.decide(now, robot_busy=False) == Job("c2", "left", 1, 1)


def test_the_part_whose_slot_frees_first_is_picked_ahead_while_both_slots_are_full():
    """Both trays full: c2 of cycle 0 (being taken now, G2 under way) and c3 (taken at step
    4, three steps on). The arm's next fetch is for cycle 1: c2 goes first, held until the
    left tray frees in a second; c1 first would hold the arm ~6 s over the feeder while the
    left tray stood empty, and put both parts in place later (10 s against 14 s here).
    """
    step_s = 2.0
    cell = AssemblyCell(CellConfig(policy="anticipative", step_s=step_s, fetch_s=5.0,
                                   margin_s=1.0, sweeps={}))
    step(cell, 0.0, 0, "G1")
    for job in (Job("c1", "right", 0, 0), Job("c2", "left", 1, 0), Job("c3", "right", 4, 0)):
        cell.stage(job, 0.0)
    step(cell, step_s, 1, "G2")  # c1 taken; the operator reaches for c2 now
    assert cell.placed == {"right": Job("c3", "right", 4, 0), "left": Job("c2", "left", 1, 0)}
    assert cell.decide(step_s + 0.1, robot_busy=False) == Job("c2", "left", 1, 1)


def test_staged_parts_are_not_fetched_again():
    cell = AssemblyCell(CellConfig(policy="anticipative"))
    cell.stage(Job("c1", "right", 0, 0), 0.0)
    cell.stage(Job("c2", "left", 1, 0), 0.0)
    step(cell, 0.0, 0)
    job = cell.decide(0.0, robot_busy=False)
    assert job is None or (job.step, job.cycle) not in ((0, 0), (1, 0))


def test_an_operator_waiting_at_empty_trays_gets_a_part_when_the_recogniser_is_lost():
    """The recogniser stuck four steps behind (it missed a take): with every tray empty
    and the operator idle, the cell fetches the next part anyway, whatever the policy."""
    for policy in ("reactive", "anticipative"):
        cell = AssemblyCell(CellConfig(policy=policy))
        cell.tray_sensor = lambda slot: False
        cell.done_jobs |= {(0, 0), (0, 1), (0, 4)}  # every part of cycle 0 fetched
        step(cell, 0.0, 4)  # the recogniser thinks c3's take is next
        job = None
        for t in np.arange(0.0, 4.0, 0.1):  # the operator stands still
            cell.on_hand(hand(t), t)
            job = job or cell.decide(t, robot_busy=False)
        assert job == Job("c1", "right", 0, 1), policy
        # the reactive cell needs the fallback; the anticipative one fetches it anyway
        assert cell.log.counts["lost_place"] == (policy == "reactive")


def test_lost_recogniser_with_every_planned_part_fetched_still_gets_the_operator_a_part():
    """The recogniser a cycle behind: the three takes it plans ahead were all fetched (and
    taken), the trays are empty, the operator waits: the cell looks further ahead."""
    cell = AssemblyCell(CellConfig(policy="reactive"))
    cell.tray_sensor = lambda slot: False
    cell.done_jobs |= {(0, 1), (0, 4), (1, 0)}
    step(cell, 0.0, 0)
    step(cell, 0.5, 1)  # the recogniser at cycle 0, step 1
    job = None
    for t in np.arange(0.5, 4.0, 0.1):
        cell.on_hand(hand(t), t)
        job = job or cell.decide(t, robot_busy=False)
    assert job == Job("c2", "left", 1, 1)


def test_the_tray_a_gesture_sweeps_past_is_closed_from_the_step_before_to_its_end():
    """The box lies beyond the left tray: the arm may not go down there from the moment the
    last screw (G4) is under way until the operator has put the hose in the box (G5)."""
    cell = AssemblyCell(CellConfig(policy="anticipative"))
    for k in range(6):
        step(cell, k, k, ASSEMBLY_TASK[k])
    assert ASSEMBLY_TASK[6:] == ("G4", "G5")
    step(cell, 6.0, 6)  # G4 expected, not begun
    assert cell.slot_open("left") and cell.slot_open("right")
    step(cell, 6.5, 6, "G4", progress=0.4)  # the screw under way: G5 comes next
    assert not cell.slot_open("left") and cell.slot_open("right")
    step(cell, 7.5, 7)  # G4 done, G5 expected
    assert not cell.slot_open("left")
    step(cell, 8.5, 7, "G5", progress=0.5)
    assert not cell.slot_open("left")
    step(cell, 9.5, 0)  # G5 done: the next cycle's first step
    assert cell.slot_open("left")
    assert cell.log.counts["sweep_closed"] == 1


def test_a_sweep_that_is_never_seen_to_end_closes_the_tray_only_for_a_while():
    cell = AssemblyCell(CellConfig(policy="anticipative", sweep_max_s=4.0))
    for k in range(7):
        step(cell, k, k, ASSEMBLY_TASK[k])
    assert not cell.slot_open("left")  # G4 under way since t = 6 s
    step(cell, 9.5, 6, "G4", progress=0.9)  # a long screw
    assert not cell.slot_open("left")
    step(cell, 9.9, 7)  # G5 expected: its own time limit starts
    assert not cell.slot_open("left")
    step(cell, 13.8, 7, "G5", progress=0.5)
    assert not cell.slot_open("left")
    step(cell, 14.0, 7)  # the recogniser never saw G5 end: the tray opens 4 s on
    assert cell.slot_open("left")


def test_a_take_closes_its_tray_while_the_hand_draws_back():
    """c3's take (G1 into the right slot): once the tray sensor sees the part go, the arm
    does not bring the next part there until the take is recognised done, or retract_s."""
    on_tray = {"right": True, "left": False}
    cell = AssemblyCell(CellConfig(policy="anticipative", retract_s=1.5))
    cell.tray_sensor = on_tray.__getitem__
    for k in range(5):
        step(cell, k, k, ASSEMBLY_TASK[k])
    cell.stage(Job("c3", "right", 4, 0), 3.0)
    step(cell, 4.3, 4, "G1", progress=0.5)
    cell.decide(4.3, robot_busy=True)
    assert cell.slot_open("right")  # the part is still there: nobody goes down anyway
    on_tray["right"] = False  # the hand lifts it
    cell.decide(4.4, robot_busy=True)
    assert cell.placed["right"] is None and not cell.slot_open("right")
    step(cell, 5.0, 5)  # G1 recognised done: the hand is back
    assert cell.slot_open("right")
    # the same take never recognised: the tray opens retract_s after the part went
    cell2 = AssemblyCell(CellConfig(policy="anticipative", retract_s=1.5))
    cell2.tray_sensor = on_tray.__getitem__
    cell2.stage(Job("c1", "right", 0, 0), 0.0)
    step(cell2, 0.0, 0)
    cell2.decide(0.5, robot_busy=True)
    step(cell2, 1.9, 0, "G1", progress=0.9)
    assert not cell2.slot_open("right")
    step(cell2, 2.1, 0, "G1", progress=0.9)
    assert cell2.slot_open("right")


def test_a_time_inside_a_closed_window_moves_to_its_end_and_chains_through_overlaps():
    assert open_at(1.0, []) == 1.0
    assert open_at(1.0, [(0.5, 2.0)]) == 2.0
    assert open_at(1.0, [(2.5, 3.0), (0.5, 2.0), (1.8, 2.6)]) == 3.0
    assert open_at(4.0, [(0.5, 2.0)]) == 4.0


def test_a_swept_tray_is_closed_from_the_step_before_the_sweep_to_its_end():
    cell = AssemblyCell(CellConfig(sweeps={"G5": ("left",)}))
    steps = [(0, k, 2.0 * i) for i, k in enumerate(range(5, 8))]  # G4 at 0 s, G5 at 2 s, G1 at 4 s
    assert [cell.task[k] for _, k, _ in steps] == ["G3", "G4", "G5"]
    steps = [(0, k, 2.0 * i) for i, k in enumerate(range(6, 8))] + [(1, 0, 4.0)]
    assert sweep_windows(cell, "left", steps) == [(0.0, 4.0)]
    assert sweep_windows(cell, "right", steps) == []
