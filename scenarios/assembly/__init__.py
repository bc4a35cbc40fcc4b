"""The assembly-anticipation scenario: a scripted operator assembles motor hoses at a table,
the top-view perception recognises the steps, and the cell's robot fetches the parts.

- `scenario`: `AssemblyConfig` and `run` (one run, lockstep);
- `operator`: the scripted `AssemblyOperator` (and its deviations from the task);
- `report`: the metrics, the Gantt chart and the report of runs compared side by side.
"""

from scenarios.assembly.operator import DEVIATIONS, AssemblyOperator
from scenarios.assembly.scenario import AssemblyConfig, RunResult, run, step_accuracy

__all__ = ["DEVIATIONS", "AssemblyConfig", "AssemblyOperator", "RunResult", "run", "step_accuracy"]
