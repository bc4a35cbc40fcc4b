"""The `gesturearm` command line: one subcommand per job (`gesturearm CMD --help` for each).

`main` (`main.py`) builds the parser; the subcommands live by subject: `perception`
(the node), `evals` (evaluations and posture training), `gestures` (the user's
vocabulary), `teleop`, `bridge` (controller, router, record, replay, ...), `assembly`.
"""

from scenarios.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
