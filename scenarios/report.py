"""Writing benchmark and scenario results: JSON for machines, a markdown table for people."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from scenarios.paths import PROJECT_ROOT, RESULTS_DIR


def write_results(json_path: Path, results: dict, table_md: str, page: str | None = None,
                  command: str = "") -> Path | None:
    """Write `results` as JSON and `table_md` beside it (same name, .md), and print the table.

    With `page` (a full run, not a smoke run), the table also becomes the results page
    `docs/results/<page>.md`, headed by the command, the commit and the machine, so the
    docs show what this code measured. Returns that page's path (None: not written, as
    when the package runs outside its source tree).
    """
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(results, indent=2))
    json_path.with_suffix(".md").write_text(table_md)
    print(table_md)
    return write_results_page(page, table_md, command) if page else None


def write_results_page(page: str, table_md: str, command: str,
                       results_dir: Path | None = None) -> Path | None:
    """`results_dir/<page>.md` (default `docs/results`, `$GESTUREARM_RESULTS_DIR` if set): the
    table under a heading that says which command, commit and machine gave it.
    """
    folder = Path(os.environ.get("GESTUREARM_RESULTS_DIR", results_dir or RESULTS_DIR))
    if not folder.parent.is_dir():
        return None
    folder.mkdir(parents=True, exist_ok=True)
    head = [f"# {page}", "",
            "Written by the command below on every full run (not by hand); it replaces the page.", "",
            f"- command: `{command or ' '.join(['gesturearm', *sys.argv[1:]])}`",
            f"- when: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}",
            f"- commit: {_commit()}",
            f"- machine: {_machine()}", "", ""]
    path = folder / f"{page}.md"
    path.write_text("\n".join(head) + table_md)
    return path


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=PROJECT_ROOT, check=False,
                             capture_output=True, text=True, timeout=10)
        # uncommitted changes to what runs (code, dependencies, shipped models), not to prose
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", "*.py",
                                "pyproject.toml", "constraints.txt", "perception/models", "urdf"],
                               cwd=PROJECT_ROOT, check=False, capture_output=True, text=True,
                               timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown (no git)"
    return (out.stdout.strip() or "unknown") + (" with uncommitted changes" if dirty else "")


def _machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} cores, {cpu}, Python {platform.python_version()}, {platform.system()}"


def p50_p99(values) -> dict:
    """Median and 99th percentile of `values`, rounded to 0.1 (same unit as the values)."""
    v = np.asarray(values, dtype=float)
    return {"p50": round(float(np.percentile(v, 50)), 1), "p99": round(float(np.percentile(v, 99)), 1)}


def limit_violations(Q, DQ, DDQ, q_min, q_max, v_max, a_max, j_max, dt_s: float) -> dict:
    """Counts of commanded samples beyond each limit (jerk by finite differences)."""
    Q, DQ, DDQ = (np.asarray(x) for x in (Q, DQ, DDQ))
    jerk = np.diff(DDQ, axis=0) / dt_s
    return {
        "position": int(np.sum((Q < q_min) | (Q > q_max))),
        "velocity": int(np.sum(np.abs(DQ) > v_max * (1 + 1e-9))),
        "acceleration": int(np.sum(np.abs(DDQ) > a_max * (1 + 1e-9))),
        "jerk": int(np.sum(np.abs(jerk) > j_max * (1 + 1e-6))),
    }
