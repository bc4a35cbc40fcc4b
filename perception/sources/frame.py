"""Depth frames: metric depth, optional amplitude, intrinsics, camera pose, capture stamp.

Camera frame: x right, y down, z forward (metres). `T_world_camera` maps
camera coordinates to the world (z up, robot base). Depth is the z coordinate
along the optical axis; 0 or NaN means no reading.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from perception.errors import PerceptionError


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics [px] of a w x h image."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float, vfov_deg: float) -> Intrinsics:
        """Intrinsics of a camera with the given field of view (e.g. pico flexx 62 x 45 deg)."""
        fx = (width / 2) / np.tan(np.radians(hfov_deg) / 2)
        fy = (height / 2) / np.tan(np.radians(vfov_deg) / 2)
        return cls(float(fx), float(fy), (width - 1) / 2, (height - 1) / 2, width, height)

    def scaled(self, factor: float) -> Intrinsics:
        """Intrinsics of the image resized by `factor` (pixel centres kept)."""
        return Intrinsics(self.fx * factor, self.fy * factor, (self.cx + 0.5) * factor - 0.5,
                          (self.cy + 0.5) * factor - 0.5, round(self.width * factor),
                          round(self.height * factor))

    def rays(self) -> np.ndarray:
        """Per-pixel ray directions with z = 1, shape (h, w, 3), camera frame."""
        u = (np.arange(self.width) - self.cx) / self.fx
        v = (np.arange(self.height) - self.cy) / self.fy
        out = np.empty((self.height, self.width, 3))
        out[..., 0] = u[None, :]
        out[..., 1] = v[:, None]
        out[..., 2] = 1.0
        return out

    def project(self, p_camera: np.ndarray) -> np.ndarray:
        """Pixel coordinates (u, v) of camera-frame points (..., 3)."""
        p = np.asarray(p_camera, dtype=float)
        z = p[..., 2]
        return np.stack([self.fx * p[..., 0] / z + self.cx, self.fy * p[..., 1] / z + self.cy], -1)


def look_at(eye: np.ndarray, target: np.ndarray, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """T_world_camera of a camera at `eye` looking at `target` (x right, y down, z forward)."""
    eye, target, up = (np.asarray(v, dtype=float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:  # looking straight along `up` (top view): pick any right
        x = np.cross(z, np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0, 0]))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


@dataclass
class DepthFrame:
    """One depth image with what is needed to put its pixels in the world."""

    depth: np.ndarray  # (h, w) float32 [m], 0 or NaN = no reading
    intrinsics: Intrinsics
    T_world_camera: np.ndarray = field(default_factory=lambda: np.eye(4))
    stamp_ns: int = 0
    amplitude: np.ndarray | None = None  # (h, w) float32 greyscale, any scale
    frame_id: str = "world"  # "camera" when no pose is known
    source: str = ""  # file name or generator, for error messages

    def __post_init__(self):
        d = self.depth
        where = f" ({self.source})" if self.source else ""
        if not isinstance(d, np.ndarray) or d.ndim != 2:
            raise PerceptionError(f"depth must be a 2-D array{where}, got {getattr(d, 'shape', type(d))}")
        if d.dtype != np.float32:
            if not np.issubdtype(d.dtype, np.floating):
                raise PerceptionError(f"depth must be float metres{where}, got dtype {d.dtype}; "
                                      "convert raw sensor units with the depth unit first")
            self.depth = d = d.astype(np.float32)
        k = self.intrinsics
        if d.shape != (k.height, k.width):
            raise PerceptionError(f"depth is {d.shape[1]}x{d.shape[0]} but the intrinsics are "
                                  f"{k.width}x{k.height}{where}")
        if self.amplitude is not None and self.amplitude.shape != d.shape:
            raise PerceptionError(f"amplitude is {self.amplitude.shape} but depth is {d.shape}{where}")
        T = np.asarray(self.T_world_camera, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise PerceptionError(f"T_world_camera must be a finite 4x4 matrix{where}")
        self.T_world_camera = T

    @property
    def valid(self) -> np.ndarray:
        """Mask of pixels with a reading."""
        return np.isfinite(self.depth) & (self.depth > 0)

    def points_camera(self, mask: np.ndarray | None = None) -> np.ndarray:
        """Back-projected points (n, 3) [m] of `mask` (default: every valid pixel), camera frame."""
        m = self.valid if mask is None else mask
        v, u = np.nonzero(m)
        z = self.depth[v, u].astype(float)
        k = self.intrinsics
        return np.stack([(u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z], axis=1)

    def to_world(self, p_camera: np.ndarray) -> np.ndarray:
        """Camera-frame points (..., 3) in the world frame."""
        T = self.T_world_camera
        return np.asarray(p_camera) @ T[:3, :3].T + T[:3, 3]

    def to_camera(self, p_world: np.ndarray) -> np.ndarray:
        """World-frame points (..., 3) in the camera frame (`to_world`'s inverse)."""
        T = self.T_world_camera
        return (np.asarray(p_world) - T[:3, 3]) @ T[:3, :3]

    @property
    def up_camera(self) -> np.ndarray:
        """World up (z) expressed in the camera frame (-y when no pose is known)."""
        if self.frame_id == "camera":
            return np.array([0.0, -1.0, 0.0])
        return self.T_world_camera[:3, :3].T @ np.array([0.0, 0.0, 1.0])
