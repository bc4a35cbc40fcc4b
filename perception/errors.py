"""Perception errors."""

from __future__ import annotations

from bridge.errors import GesturearmError


class PerceptionError(GesturearmError):
    """A depth frame or source that cannot be used; the message names the file and the problem."""
