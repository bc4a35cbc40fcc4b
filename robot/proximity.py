"""Speed and separation monitoring in the spirit of ISO/TS 15066: slower as a hand nears the arm.

The distance is from each hand the perception sees (both sides, world frame)
to the nearest of a few points on the arm (links 3 to 7 and the TCP), minus a
body radius for the arm. The speed scale falls linearly from 1 at `slow_m` to
0 at `stop_m`; a hand not seen for `forget_s` no longer counts (a lost hand is
the clutch's business: it stops the arm anyway).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from bridge.messages import HandState
from robot.model import ArmModel

ARM_POINTS = ("iiwa_link_3", "iiwa_link_4", "iiwa_link_5", "iiwa_link_6", "iiwa_link_7", "tcp")


@dataclass
class ProximityConfig:
    """Distances [m] from a hand to the arm's surface."""

    slow_m: float = 0.50  # full speed beyond this
    stop_m: float = 0.15  # standstill at or below this
    arm_radius_m: float = 0.07  # the links' radius (iiwa 14: ~0.065-0.075 m)
    forget_s: float = 0.3


class ProximityMonitor:
    """Keeps the newest position of each hand; gives the speed scale for an arm configuration."""

    def __init__(self, arm: ArmModel, config: ProximityConfig | None = None):
        self.arm = arm
        self.config = config or ProximityConfig()
        self._ids = [arm.frame_id(n) for n in ARM_POINTS]
        self._hands: dict[str, tuple[np.ndarray, int]] = {}
        self.min_distance_m = np.inf

    def on_hand(self, msg: HandState, now_ns: int) -> None:
        """A validated HandState (world frame)."""
        if msg.detected and msg.frame_id == "world":
            self._hands[msg.side] = (np.asarray(msg.centre, dtype=float), now_ns)
        else:
            self._hands.pop(msg.side, None)

    def arm_points(self, q: np.ndarray) -> np.ndarray:
        """World positions of the monitored arm points for configuration q."""
        m, d = self.arm.model, self.arm.data
        pin.forwardKinematics(m, d, q)
        pin.updateFramePlacements(m, d)
        return np.array([d.oMf[i].translation for i in self._ids])

    def scale(self, q: np.ndarray, now_ns: int) -> float:
        """Speed scale in [0, 1] for the arm at q; updates `min_distance_m`."""
        cfg = self.config
        fresh = [p for p, t in self._hands.values() if now_ns - t <= cfg.forget_s * 1e9]
        if not fresh:
            self.min_distance_m = np.inf
            return 1.0
        pts = self.arm_points(q)
        d = min(float(np.min(np.linalg.norm(pts - h, axis=1))) for h in fresh) - cfg.arm_radius_m
        self.min_distance_m = d
        return float(np.clip((d - cfg.stop_m) / (cfg.slow_m - cfg.stop_m), 0.0, 1.0))
