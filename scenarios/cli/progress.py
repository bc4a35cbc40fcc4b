"""A progress bar on stderr for the commands' long loops."""

from __future__ import annotations

import sys


def progress(it, desc: str, unit: str = "img"):
    """`it` with a tqdm progress bar on stderr (gone when done)."""
    from tqdm import tqdm

    return tqdm(it, desc=desc, unit=unit, file=sys.stderr, leave=False)
