"""Speed and separation monitoring in the spirit of ISO/TS 15066: slower as a hand nears the arm.

The distance is from each hand the perception sees (both sides, world frame)
to the arm's axis (the segments joining links 3 to 7 and the TCP), minus a
body radius for the arm; a hand not seen for `forget_s` no longer counts (a
lost hand is the clutch's business: it stops the arm anyway).

Two laws, both at a standstill at or below `stop_m`:
- clock scaling (`v_full_mps` None): the speed scale falls linearly from 1 at
  `slow_m` to 0 at `stop_m`, whatever the arm is doing;
- speed limit (`v_full_mps` set), as ISO/TS 15066 separation monitoring means
  it: the distance sets the speed the arm may have, from `v_full_mps` at
  `slow_m` down to 0 at `stop_m`, and the scale is that limit over the speed
  the arm would have at full scale (`speed_mps`). A slow motion near a hand
  (a gripper closing, the last centimetres onto a tray) goes on at its own
  pace; a fast one is brought down to the limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from bridge.geometry import polyline_distance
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
    v_full_mps: float | None = None  # speed allowed at slow_m [m/s]; None: clock scaling

    def __post_init__(self) -> None:
        if not self.slow_m > self.stop_m:
            raise ValueError(f"slow_m ({self.slow_m}) must be larger than stop_m ({self.stop_m})")
        if self.v_full_mps is not None and not self.v_full_mps > 0:
            raise ValueError(f"v_full_mps must be positive or None, got {self.v_full_mps}")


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

    def scale(self, q: np.ndarray, now_ns: int, speed_mps: float | None = None) -> float:
        """Speed scale in [0, 1] for the arm at q; updates `min_distance_m`.

        `speed_mps`: how fast the arm's fastest point would move at full scale now [m/s];
        with the speed-limit law (`v_full_mps`) it is required.
        """
        cfg = self.config
        fresh = [p for p, t in self._hands.values() if now_ns - t <= cfg.forget_s * 1e9]
        if not fresh:
            self.min_distance_m = np.inf
            return 1.0
        pts = self.arm_points(q)
        d = polyline_distance(np.array(fresh), pts) - cfg.arm_radius_m
        self.min_distance_m = d
        ramp = min(max((d - cfg.stop_m) / (cfg.slow_m - cfg.stop_m), 0.0), 1.0)
        if cfg.v_full_mps is None or ramp <= 0.0:
            return ramp
        if speed_mps is None:
            raise ValueError("speed_mps is needed with the speed-limit law (v_full_mps set)")
        return float(min(1.0, cfg.v_full_mps * ramp / max(float(speed_mps), 1e-6)))
