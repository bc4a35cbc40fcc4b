"""`gesturearm secure init DIR`: a CA, a certificate per role, a Zenoh config per role."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def _secure_init(args: argparse.Namespace) -> int:
    from bridge.secure import ROLES, init_secure

    files = init_secure(Path(args.dir), args.cell, args.host or None, args.days)
    print(json.dumps({"dir": str(args.dir), "cell": args.cell, "files": len(files),
                      "configs": {r: str(Path(args.dir) / f"{r}.json5") for r in ROLES}}, indent=1))
    print(f"Give each host only its role's files: <role>.json5, <role>.pem, <role>.key and ca.pem; "
          f"keep ca.key offline. Every node takes --zenoh-config {args.dir}/<role>.json5 and tls/ "
          "endpoints (docs/security.md).")
    return 0


def add_secure_command(sub: argparse._SubParsersAction) -> None:
    """`gesturearm secure init`."""
    s = sub.add_parser("secure", help="make a secure cell: mutual TLS and access control for Zenoh")
    ss = s.add_subparsers(dest="what", metavar="WHAT", required=True)
    p = ss.add_parser("init", help="a CA, certificates and Zenoh configs for the cell's roles",
                      description="Writes into DIR: ca.pem and ca.key (the cell's CA), and for each role "
                      "(perception, controller, operator, observer, router) a certificate and key "
                      "(common name gesturearm-<cell>-<role>, naming the --host names and addresses) and "
                      "a Zenoh config <role>.json5: mutual TLS with that certificate, and access "
                      "control denying everything but what the roles may: perception puts "
                      "perception/** and its liveliness token, the controller robot/state and "
                      "robot/cell, the operator robot/command; the observer only subscribes. Use "
                      "tls/HOST:PORT endpoints.")
    p.add_argument("dir", help="the folder to write (must not hold a CA yet)")
    p.add_argument("--cell", default="default", help="the cell's name (default %(default)s)")
    p.add_argument("--host", action="append", default=[], metavar="NAME_OR_IP",
                   help="a name or address the listeners are reached at (repeatable; default "
                        "localhost and 127.0.0.1)")
    p.add_argument("--days", type=int, default=365, help="certificate lifetime (the CA's: 5x)")
    p.set_defaults(func=_secure_init)
