"""`gesturearm command stop|hold|home|resume`: an operator's command to the cell's arm."""

from __future__ import annotations

import argparse
import getpass
import json
import socket
import time

from bridge.errors import GesturearmError
from bridge.transport import add_transport_args, transport_from_args

HELP = {"stop": "halt smoothly at the next tick and stay stopped (no hand or gesture moves the arm) "
                "until resume",
        "hold": "let go of the clutch and hold (a fresh open palm engages again)",
        "home": "go to the home pose (refused while stopped)",
        "resume": "end a stop; the arm still waits for a fresh engaging palm"}


def _command(args: argparse.Namespace) -> int:
    from bridge.messages import RobotCommand
    from bridge.transport import Node

    source = args.source or f"cli:{getpass.getuser()}@{socket.gethostname()}"[:128]
    # seq from the clock: every command of every invocation is newer than the one before
    msg = RobotCommand(time.time_ns(), time.time_ns() // 1000, args.what, source)
    with Node("operator", transport_from_args(args)) as node:
        if not node.wait_for_subscriber(node.keys.robot_command, args.wait):
            raise GesturearmError(f"no controller subscribes to {node.keys.robot_command} "
                                  f"(waited {args.wait} s): is it running, on this cell and network?")
        node.publish(node.keys.robot_command, msg, check=True)
        time.sleep(0.2)  # let the sample leave before the session closes
    print(json.dumps({"sent": args.what, "key": node.keys.robot_command, "source": source,
                      "stamp_ns": msg.stamp_ns}))
    return 0


def add_command_command(sub: argparse._SubParsersAction) -> None:
    """`gesturearm command`."""
    p = sub.add_parser("command", help="an operator's command: stop, hold, home, resume",
                       description="Sends one RobotCommand to the cell's controller. "
                       + " ".join(f"{k}: {v}." for k, v in HELP.items())
                       + " In a secure cell, use the operator role's --zenoh-config.")
    p.add_argument("what", choices=list(HELP), help="the command")
    p.add_argument("--wait", type=float, default=5.0,
                   help="seconds to wait for the controller's subscription (default %(default)s)")
    p.add_argument("--source", default=None, help="who sends it (default cli:USER@HOST)")
    add_transport_args(p)
    p.set_defaults(func=_command)
