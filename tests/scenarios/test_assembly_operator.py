"""The synthetic assembly operator: one script, whatever the robot does.

Comparing two policies "on the same operators" needs the operator's own work
(its rests, gestures and deviations) to be identical in both runs; only the
waits for parts, which the robot causes, may differ.
"""

from __future__ import annotations

from scenarios.assembly.operator import AssemblyOperator
from scenarios.assembly.scenario import deviation_plan

FRAMES = 15 * 300  # five minutes at the top view's 15 Hz: bounded whatever happens


def _drive(refill_frames: int, cycles: int = 2) -> AssemblyOperator:
    """Run the operator against a reactive robot: once the operator waits for a part, the
    robot puts it in its tray `refill_frames` later."""
    op = AssemblyOperator([200, 201], cycles, deviation_plan(cycles), seed=3)
    slots = {"left": True, "right": True}
    asked = None  # frame the operator started waiting
    took = -FRAMES  # frame of the last take: the arm is busy for a while after it
    for i in range(FRAMES):
        if op.done:
            break
        waiting = op.current is not None and op.current.kind == "wait"
        asked = (asked if asked is not None else i) if waiting else None
        if waiting and i - asked >= refill_frames:
            slots = {"left": True, "right": True}
        op.next_pose(i / op.fps, dict(slots), waiting or i - took < 45)
        if op.take_now is not None:
            slots[op.take_now], took = False, i
    assert op.done, "the operator did not finish its cycles"
    return op


def test_the_operators_own_work_does_not_depend_on_the_robot():
    fast, slow = _drive(refill_frames=3), _drive(refill_frames=60)
    script = lambda op: [(a.kind, a.step, a.cycle, a.deviation, a.frames)  # noqa: E731
                         for a in op.run.activities if a.kind != "wait"]
    waited = lambda op: sum(a.t1 - a.t0 for a in op.run.activities if a.kind == "wait")  # noqa: E731
    assert waited(slow) > waited(fast) + 5.0  # the slow robot did make the operator wait
    assert any(a.kind == "reach" for a in slow.run.activities)
    assert script(fast) == script(slow)


def test_once_done_the_operator_rests_and_ends_no_more_cycles():
    op = _drive(refill_frames=3, cycles=1)
    ends = list(op.run.cycle_ends)
    for i in range(30):  # the scenario runs on a little after the last gesture
        assert op.next_pose(100.0 + i / op.fps, {"left": True, "right": True}, False) is not None
    assert op.run.cycle_ends == ends and len(ends) == 1
