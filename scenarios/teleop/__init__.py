"""`gesturearm teleop`: a synthetic operator steers the simulated arm through the whole pipeline.

- `config`: `TeleopRunConfig` (the run's settings, from TOML);
- `run`: the lockstep run (`run_lockstep`, `main_lockstep`);
- `realtime`: perception and controller as two processes over Zenoh (`--realtime`);
- `metrics` and `report`: what a run measured, as JSON, markdown and PNG;
- `script`: the scripted session (what the operator does, second by second).
"""

from scenarios.teleop.config import POINT_TOLERANCE_M, TeleopRunConfig
from scenarios.teleop.metrics import teleop_metrics
from scenarios.teleop.report import report_md
from scenarios.teleop.run import main_lockstep, run_lockstep

__all__ = ["POINT_TOLERANCE_M", "TeleopRunConfig", "main_lockstep", "report_md", "run_lockstep",
           "teleop_metrics"]
