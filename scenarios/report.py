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
