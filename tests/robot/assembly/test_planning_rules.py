"""The plan's timing rules on hand-made step times."""

from __future__ import annotations

from robot.assembly import AssemblyCell, CellConfig
from robot.assembly.planning import open_at, sweep_windows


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
