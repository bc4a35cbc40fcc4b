"""Writing benchmark and scenario results: JSON for machines, a markdown table for people."""

from __future__ import annotations

import json
from pathlib import Path


def write_results(json_path: Path, results: dict, table_md: str) -> None:
    """Write `results` as JSON and `table_md` beside it (same name, .md), and print the table."""
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(results, indent=2))
    json_path.with_suffix(".md").write_text(table_md)
    print(table_md)
