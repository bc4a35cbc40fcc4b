"""Body orientation from depth: a quantised HMM over the upper body's heading (the arm-gesture seed's way).

The seed tracks the body's orientation with an HMM over quantised angles;
here the states are heading offsets from a nominal facing (`facing_world`,
the operator facing the camera), `bins_deg` apart over +-`range_deg`. Per
frame:

- observation: the chest's horizontal direction. The depth pixels of a box
  below the tracked head (0.18-0.40 of the operator's height down, +-0.13
  of it sideways, near the chest's median depth) are lifted to the world;
  a line fitted to them in the floor plane (PCA, then once more without the
  points more than 3 cm off it: an arm in front of the chest) is the
  chest's breadth, its normal toward the camera the heading;
- emission: Gaussian in the angle (`sigma_deg`) with an outlier floor (a
  chest hidden by both arms says little);
- transition: to the same or a neighbouring bin (Gaussian, `step_deg`); no
  observation: prediction only.

`update` returns the most probable bin's facing (a unit vector in the floor
plane), which the particle filter hangs its arm model from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.body import HEAD_POINT_HEIGHT, HEAD_TO_SHOULDER_SIDE
from perception.sources.frame import DepthFrame


@dataclass
class OrientationConfig:
    """Settings of the orientation HMM."""

    range_deg: float = 60.0
    bins_deg: float = 7.5
    sigma_deg: float = 10.0  # the observation's spread
    step_deg: float = 6.0  # the heading's change per frame (transition spread)
    outlier: float = 0.1  # weight of an observation that says nothing
    min_points: int = 30


def _yaw(v: np.ndarray) -> float:
    return float(np.arctan2(v[1], v[0]))


class BodyOrientationHMM:
    """Forward filter over quantised heading offsets; one per operator."""

    def __init__(self, facing_world: np.ndarray, floor_z: float, config: OrientationConfig | None = None):
        self.config = c = config or OrientationConfig()
        self.nominal = _yaw(np.asarray(facing_world, float))
        self.floor_z = floor_z
        self.offsets = np.radians(np.arange(-c.range_deg, c.range_deg + 1e-9, c.bins_deg))
        d = self.offsets[:, None] - self.offsets[None, :]
        T = np.exp(-0.5 * (d / np.radians(c.step_deg)) ** 2)
        self.transition = T / T.sum(axis=0, keepdims=True)  # column j: from bin j
        self.reset()

    def reset(self) -> None:
        """Forget the belief: uniform over the bins."""
        self.belief = np.full(len(self.offsets), 1.0 / len(self.offsets))

    def observe(self, frame: DepthFrame, head_world: np.ndarray) -> float | None:
        """The chest's heading offset from nominal [rad] in this frame, or None."""
        c = self.config
        head = np.asarray(head_world, float)
        H = float(head[2] - self.floor_z) / HEAD_POINT_HEIGHT
        T = frame.T_world_camera
        k = frame.intrinsics
        hc = T[:3, :3].T @ (head - T[:3, 3])
        if hc[2] <= 0.1:
            return None
        # the box's corners in the image, at the head's depth
        lateral = T[:3, 0] * np.array([1.0, 1.0, 0.0])
        lateral /= max(float(np.linalg.norm(lateral)), 1e-9)
        corners = []
        for dz in (-0.18 * H, -0.40 * H):
            for dy in (-HEAD_TO_SHOULDER_SIDE * H, HEAD_TO_SHOULDER_SIDE * H):
                p = head + np.array([0.0, 0.0, dz]) + dy * lateral
                pc = T[:3, :3].T @ (p - T[:3, 3])
                corners.append((k.fx * pc[0] / pc[2] + k.cx, k.fy * pc[1] / pc[2] + k.cy))
        cu, cv = np.array(corners).T
        u0, u1 = int(max(np.floor(cu.min()), 0)), int(min(np.ceil(cu.max()) + 1, k.width))
        v0, v1 = int(max(np.floor(cv.min()), 0)), int(min(np.ceil(cv.max()) + 1, k.height))
        if u1 - u0 < 3 or v1 - v0 < 3:
            return None
        z = frame.depth[v0:v1, u0:u1].astype(float)
        ok = np.isfinite(z) & (z > 0) & (np.abs(z - hc[2]) < 0.4)
        if ok.sum() < c.min_points:
            return None
        zm = float(np.median(z[ok]))
        ok &= np.abs(z - zm) < 0.15
        if ok.sum() < c.min_points:
            return None
        vv, uu = np.nonzero(ok)
        zz = z[ok]
        pc = np.stack([(uu + u0 - k.cx) / k.fx * zz, (vv + v0 - k.cy) / k.fy * zz, zz], axis=1)
        xy = (pc @ T[:3, :3].T + T[:3, 3])[:, :2]
        keep = np.ones(len(xy), bool)
        for _ in range(2):
            m = xy[keep].mean(axis=0)
            w, V = np.linalg.eigh(np.cov((xy[keep] - m).T))
            normal = V[:, 0]  # the smallest spread: across the chest
            off = np.abs((xy - m) @ normal)
            keep = off < 0.03
            if keep.sum() < c.min_points:
                return None
        to_cam = T[:2, 3] - m
        if normal @ to_cam < 0:
            normal = -normal
        if w[1] < 4 * w[0]:  # no breadth to speak of: not a chest
            return None
        return float(np.angle(np.exp(1j * (_yaw(normal) - self.nominal))))

    def update(self, frame: DepthFrame, head_world: np.ndarray | None) -> np.ndarray:
        """One frame: predict, weigh by the observation (if any); the facing of the best bin."""
        c = self.config
        self.belief = self.transition @ self.belief
        obs = self.observe(frame, head_world) if head_world is not None else None
        if obs is not None:
            lik = (1 - c.outlier) * np.exp(-0.5 * ((self.offsets - obs) / np.radians(c.sigma_deg)) ** 2) \
                + c.outlier
            self.belief = self.belief * lik
            self.belief /= self.belief.sum()
        return self.facing()

    def heading_offset(self) -> float:
        """The most probable bin's offset from nominal [rad]."""
        return float(self.offsets[int(np.argmax(self.belief))])

    def facing(self) -> np.ndarray:
        """The most probable facing, a unit vector in the floor plane (world)."""
        yaw = self.nominal + self.heading_offset()
        return np.array([np.cos(yaw), np.sin(yaw), 0.0])
