"""Key expressions: `gesturearm/<cell>/...`, with `<cell>` configurable (see DESIGN.md)."""

from __future__ import annotations

import re

from bridge.errors import GesturearmError

ROOT = "gesturearm"
_CELL = re.compile(r"^[A-Za-z0-9_\-]{1,64}$")


class Keys:
    """All key expressions of one cell."""

    def __init__(self, cell: str = "default"):
        if not _CELL.match(cell):
            raise GesturearmError(
                f"cell name {cell!r} must be 1-64 letters, digits, '_' or '-' (no '/', '*', '$')"
            )
        self.cell = cell
        base = f"{ROOT}/{cell}"
        self.all = f"{base}/**"
        self.assembly = f"{base}/perception/assembly"
        self.robot_state = f"{base}/robot/state"
        self.robot_command = f"{base}/robot/command"
        self.cell_state = f"{base}/robot/cell"
        self.alive_all = f"{base}/alive/*"
        self._base = base

    def hand(self, side: str) -> str:
        """HandState key of one side."""
        return f"{self._base}/perception/hand/{side}"

    def gesture(self, side: str) -> str:
        """GestureState key of one side."""
        return f"{self._base}/perception/gesture/{side}"

    def view(self, name: str) -> str:
        """Topic of a Foxglove view (`image`, `hands`, `arm`, `tf`, ...): in recordings and the
        live server only, never put on Zenoh.
        """
        return f"{self._base}/view/{name}"

    def alive(self, node: str) -> str:
        """Liveliness token key of one node."""
        return f"{self._base}/alive/{node}"
