"""The collaborative assembly state machine: which component, when, how fast.

`AssemblyCell` (`cell`) takes the recogniser's AssemblySteps and the operator's
HandStates and decides which fetch to start; `planning` holds the anticipative
plan's timing rules; `config` the settings (`CellConfig`), the takes (`TAKES`), the
fetch `Job` and the `CellLog`.
"""

from robot.assembly.cell import AssemblyCell
from robot.assembly.config import TAKES, CellConfig, CellEvent, CellLog, CellTransition, Job

__all__ = ["TAKES", "AssemblyCell", "CellConfig", "CellEvent", "CellLog", "CellTransition", "Job"]
