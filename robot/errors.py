"""Errors of the robot stack; each names what was wrong and the valid options."""

from __future__ import annotations

from bridge.errors import GesturearmError


class RobotError(GesturearmError):
    """Base class of robot-side errors."""


class FrameNotFound(RobotError):
    """A frame name that the model does not have."""

    def __init__(self, name: str, available: list[str]):
        self.name = name
        self.available = available
        super().__init__(
            f"Frame '{name}' does not exist in the model. Available frame names: "
            + ", ".join(available)
        )


class InvalidTarget(RobotError):
    """A pose or joint target that cannot be used (NaN/inf, wrong shape, not a rotation)."""


class TrajectoryError(RobotError):
    """Ruckig returned an error result; the code and its name are kept."""

    def __init__(self, code: int, name: str, detail: str = ""):
        self.code = code
        self.result_name = name
        msg = f"Ruckig failed with result {code} ({name})"
        super().__init__(msg + (f": {detail}" if detail else ""))


class ConfigError(RobotError):
    """A settings file that cannot be used; the message names the file, the key and the range."""
