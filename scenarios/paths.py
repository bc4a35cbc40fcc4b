"""Where the project's folders are: its root (the source tree the package runs from), the
shared real recordings beside it, and the results pages under docs/.
"""

from __future__ import annotations

from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = PROJECT_ROOT.parent / "shared" / "data"  # a user's clone has none: pass --data
RESULTS_DIR = PROJECT_ROOT / "docs" / "results"
