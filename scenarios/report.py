"""Writing benchmark and scenario results: JSON for machines, a markdown table for people."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def write_results(json_path: Path, results: dict, table_md: str) -> None:
    """Write `results` as JSON and `table_md` beside it (same name, .md), and print the table."""
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(results, indent=2))
    json_path.with_suffix(".md").write_text(table_md)
    print(table_md)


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
