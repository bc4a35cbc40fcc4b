"""Which part to fetch first, and when a tray is free and open: the anticipative plan's
timing rules, on the step times the cell predicts (`AssemblyCell.upcoming_steps`).
"""

from __future__ import annotations

from typing import Protocol

from robot.assembly.config import TAKES, CellConfig


class PlanState(Protocol):
    """What the plan reads of the cell (`robot.assembly.AssemblyCell`)."""

    config: CellConfig
    task: tuple[str, ...]
    step: int  # the step under way (or next)

    @property
    def fetch_duration(self) -> float:
        """The expected duration of a fetch [s]."""
        ...

    def step_duration(self, gesture: str) -> float:
        """This operator's expected duration of a step of `gesture` [s]."""
        ...


def sweep_windows(cell: PlanState, slot: str, steps: list) -> list[tuple[float, float]]:
    """When (from now [s]) `slot` is predicted closed by a sweeping gesture: from the start
    of the step before it to its end (`slot_open`'s rule, on the predicted step times).
    """
    sweeps = cell.config.sweeps
    out = []
    for i, (_c, k, t) in enumerate(steps):
        if slot in sweeps.get(cell.task[k], ()) and i + 1 < len(steps):
            out.append((steps[i - 1][2] if i > 0 else 0.0, steps[i + 1][2]))
    return out


def open_at(t: float, windows: list[tuple[float, float]]) -> float:
    """The first time >= t outside every window."""
    for a, b in sorted(windows):
        if a <= t < b:
            t = b
    return t


def first_fetch(cell: PlanState, takes: list, free: list, upcoming: list,
                steps: list) -> tuple[int, int, float]:
    """Which part to fetch first: the next take's, or the first later one for the other
    slot? Whichever order leaves the parts less late, on the predicted step times; ties
    ("asap"): the order that has both in place sooner; then the part whose slot is free,
    then the next take's.

    Either slot may still hold the part of the take before: the part is then picked
    ahead (the robot holds it above the feeder until the slot is free), and an arm
    holding a part is an arm that cannot fetch another. A slot a gesture will sweep past
    (`sweeps`) takes a part only before or after that gesture. `steps`: upcoming_steps().
    """
    x = takes[0]
    slot_x = TAKES[x[1]][1]
    others = [f for f in takes if TAKES[f[1]][1] != slot_x]
    if not others:
        return x  # nothing else to do (picked ahead if its slot is busy)
    y = others[0]
    x_free, y_free = x in free, y in free
    F, margin = cell.fetch_duration, cell.config.margin_s
    pick, place = 0.55 * F, 0.45 * F  # feeder -> lifted part; lifted part -> slot, back
    t_x, t_y = slot_free_in(cell, x, x_free, upcoming), slot_free_in(cell, y, y_free, upcoming)
    win_x = sweep_windows(cell, slot_x, steps)
    win_y = sweep_windows(cell, TAKES[y[1]][1], steps)
    need_x, need_y = x[2] - margin, y[2] - margin
    # order A: x first (placed once its slot is free and open), then y
    ax = open_at(max(pick, t_x), win_x) + place
    ay = open_at(max(ax + pick, t_y), win_y) + place
    late_a = max(0.0, ax - need_x, ay - need_y)
    # order B: y first, then x
    by = open_at(max(pick, t_y), win_y) + place
    bx = open_at(max(by + pick, t_x), win_x) + place
    late_b = max(0.0, by - need_y, bx - need_x)
    if late_a != late_b:
        return x if late_a < late_b else y
    # neither order late (or both as late): as soon as it can ("asap"), the order that has
    # both parts in place sooner, so the arm does not stand holding a part while the other
    # slot is free; then the part whose slot is free, then the next take's
    end_a, end_b = max(ax, ay), max(bx, by)
    if cell.config.start == "asap" and end_a != end_b:
        return x if end_a < end_b else y
    return y if y_free and not x_free else x


def slot_free_in(cell: PlanState, take: tuple[int, int, float], is_free: bool, upcoming: list) -> float:
    """Seconds until the slot of `take` is free: now if it is, else once the operator has
    taken the part in it, that of the take before in the same slot (under way now when it
    is not among the upcoming ones), halfway through that step.
    """
    if is_free:
        return 0.0
    slot = TAKES[take[1]][1]
    before = [(t, k) for _c, k, t in upcoming if TAKES[k][1] == slot and t < take[2]]
    t0, k0 = before[-1] if before else (0.0, cell.step)
    return t0 + 0.5 * cell.step_duration(cell.task[k0])
