"""Safety rules of the controller: status codes, workspace box, singularity speed scaling.

Status codes follow MoveIt Servo's idea (`moveit_servo/status_codes.hpp`):
every control tick says why the arm is slowing or stopped.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np


class Status(IntEnum):
    """Why the arm moves as it does this tick (0 = nothing in the way)."""

    OK = 0
    DECELERATE_FOR_SINGULARITY = 1
    HALT_FOR_SINGULARITY = 2
    JOINT_BOUND = 3
    WORKSPACE_BOUND = 4
    UNREACHABLE = 5
    STALE_INPUT = 6
    HOLD = 7  # commanded stop / hold, or no target yet
    DECELERATE_FOR_PROXIMITY = 8  # a person is close: speed scaled down
    COLLISION = 9  # a link is at the stop margin of another, the table or a fixed box
    DECELERATE_FOR_COLLISION = 10  # a link closing on something: speed scaled down

    @property
    def label(self) -> str:
        """Lower-case name for logs and messages."""
        return self.name.lower()


@dataclass(frozen=True)
class Workspace:
    """Axis-aligned box the TCP target is clamped into, world frame [m]."""

    lo: tuple[float, float, float] = (0.15, -0.75, 0.015)  # z: fingertips 1.5 cm below the TCP
    hi: tuple[float, float, float] = (0.95, 0.75, 1.10)

    def clamp(self, p_world: np.ndarray) -> tuple[np.ndarray, bool]:
        """The nearest point inside the box, and whether `p_world` was outside."""
        # plain floats: numpy calls on a 3-vector cost more (control tick)
        x, y, z = p_world.tolist()
        (lx, ly, lz), (hx, hy, hz) = self.lo, self.hi
        c = (min(max(x, lx), hx), min(max(y, ly), hy), min(max(z, lz), hz))
        if c == (x, y, z):
            return p_world, False
        return np.array(c), True


@dataclass(frozen=True)
class SingularityScaling:
    """Speed scale from manipulability: 1 above `slow`, down to 0 at `halt`."""

    slow: float = 0.03
    halt: float = 0.006

    def scale(self, manipulability: float) -> float:
        """Speed scale in [0, 1] for this manipulability."""
        return min(max((manipulability - self.halt) / (self.slow - self.halt), 0.0), 1.0)


@dataclass(frozen=True)
class SafetyConfig:
    """All safety settings of the controller."""

    workspace: Workspace = field(default_factory=Workspace)
    singularity: SingularityScaling = field(default_factory=SingularityScaling)
    stale_timeout_s: float = 0.15  # [s] age of the newest target before a stop
    min_singularity_scale: float = 0.05  # still allowed when moving away from a singularity
