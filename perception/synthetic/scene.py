"""A rendered scene: camera, operator, table and (optionally) the robot arm, with ground truth.

Cameras (world frame, z up; the robot base at the origin faces +x, the
operator stands across the table at x ~ 1.6-2.5 m facing -x):
- `front`: a ToF camera on the robot side at 1.3 m height, looking at the
  operator's chest (the ToF hand-guidance seed);
- `top`: a camera 1.2 m above the operator's head height, looking down
  over the operator and the table edge (the assembly seed).
Resolutions: 224x171 (PMD pico flexx, 62 x 45 deg), 320x240 and 640x480
(Kinect, 57 x 43 deg).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from perception.sources.frame import DepthFrame, Intrinsics, look_at
from perception.synthetic.human import BodyPose, HandTruth, Operator
from perception.synthetic.noise import TofNoise, apply_amplitude_noise, apply_noise
from perception.synthetic.raycast import Box, Capsule, Plane, Primitive, Sphere, finish, render_layer

# The world is the robot's base frame (DESIGN.md): the robot stands on its table,
# whose top is z = 0, and the operator on the floor 0.75 m below it.
FLOOR_Z = -0.75  # [m]

RESOLUTIONS = {
    "224x171": (224, 171, 62.0, 45.0),
    "320x240": (320, 240, 57.0, 43.0),
    "640x480": (640, 480, 57.0, 43.0),
}


def intrinsics_for(resolution: str) -> Intrinsics:
    """Intrinsics of a named resolution (see RESOLUTIONS)."""
    if resolution not in RESOLUTIONS:
        raise ValueError(f"resolution must be one of {', '.join(RESOLUTIONS)}, got {resolution!r}")
    w, h, hf, vf = RESOLUTIONS[resolution]
    return Intrinsics.from_fov(w, h, hf, vf)


# Bump when rendered images change: the default models are trained on them, and their cache
# files carry this number. 2: box faces shaded by their own normals (raycast._hit_box),
# and the amplitude image's noise (noise.apply_amplitude_noise).
RENDER_VERSION = 2


@dataclass
class Camera:
    """A camera: intrinsics and pose."""

    intrinsics: Intrinsics
    T_world_camera: np.ndarray

    @classmethod
    def front(cls, resolution: str = "224x171", operator_x: float = 1.9,
              height: float = 1.3, look_at_z: float = 1.25) -> Camera:
        """A front camera (a ToF on the robot side) facing the operator."""
        eye = np.array([0.25, 0.0, FLOOR_Z + height])  # heights above the floor
        return cls(intrinsics_for(resolution),
                   look_at(eye, np.array([operator_x, 0.0, FLOOR_Z + look_at_z])))

    @classmethod
    def top(cls, resolution: str = "224x171", operator_x: float = 1.45,
            height: float = 2.9) -> Camera:
        """A top camera above the assembly table."""
        eye = np.array([operator_x - 0.25, 0.0, FLOOR_Z + height])
        return cls(intrinsics_for(resolution),
                   look_at(eye, np.array([operator_x - 0.3, 0.0, FLOOR_Z]), up=(-1.0, 0.0, 0.0)))


@dataclass
class SceneConfig:
    """What else is in view."""

    table: bool = True
    table_x: tuple[float, float] = (0.3, 1.2)  # [m] the table spans x in world
    table_top_z: float = 0.0  # [m] the robot's table (world = robot base frame)
    noise: TofNoise = field(default_factory=TofNoise)


@dataclass
class RenderedFrame:
    """A frame and its ground truth."""

    frame: DepthFrame
    hands: dict[str, HandTruth]
    hand_visible: dict[str, float]  # visible pixel count of each hand
    part_index: np.ndarray  # (h, w) primitive index per pixel (-1: none)
    labels: list[str]  # part label of each primitive

    def in_view(self, side: str, margin_px: float = 3.0, min_px: int = 40,
                whole: bool = True) -> bool:
        """The hand lies wholly inside the image and at least `min_px` of it are seen.

        Wholly: its tip, wrist and centre `margin_px` inside the border, and (`whole`)
        none of its pixels on the `margin_px` outermost rows and columns (a finger or a
        fist's side can cross the border while those three points lie inside).
        """
        t = self.hands[side]
        k = self.frame.intrinsics
        T_cw = np.linalg.inv(self.frame.T_world_camera)
        pts = np.array([t.tip, t.wrist, t.centre]) @ T_cw[:3, :3].T + T_cw[:3, 3]
        if np.any(pts[:, 2] <= 0.1):
            return False
        uv = k.project(pts)
        inside = ((uv[:, 0] >= margin_px) & (uv[:, 0] <= k.width - 1 - margin_px)
                  & (uv[:, 1] >= margin_px) & (uv[:, 1] <= k.height - 1 - margin_px))
        if not (bool(np.all(inside)) and self.hand_visible[side] >= min_px):
            return False
        if whole:
            m = max(1, int(np.ceil(margin_px)))
            ids = [i for i, lab in enumerate(self.labels) if lab == f"hand_{side}"]
            idx = self.part_index
            rim = np.concatenate([idx[:m].ravel(), idx[-m:].ravel(), idx[:, :m].ravel(),
                                  idx[:, -m:].ravel()])
            if np.isin(rim, ids).any():
                return False
        return True


def _to_camera(p: Primitive, T_cw: np.ndarray) -> Primitive:
    R, t = T_cw[:3, :3], T_cw[:3, 3]
    if isinstance(p, Sphere):
        return Sphere(R @ p.c + t, p.r, p.albedo)
    if isinstance(p, Capsule):
        return Capsule(R @ p.a + t, R @ p.b + t, p.r, p.albedo)
    return Box(R @ p.c + t, R @ p.R, p.h, p.albedo)


class SceneRenderer:
    """Renders operator poses through one camera; keeps the ray table between frames."""

    def __init__(self, camera: Camera, config: SceneConfig | None = None,
                 extra: list[Primitive] | None = None):
        self.camera = camera
        self.config = config or SceneConfig()
        self._rays = camera.intrinsics.rays()
        self._T_cw = np.linalg.inv(camera.T_world_camera)
        self.static: list[Primitive] = list(extra or [])
        cfg = self.config
        if cfg.table:
            x0, x1 = cfg.table_x
            self.static.append(Box(np.array([(x0 + x1) / 2, 0.0, cfg.table_top_z - 0.02]),
                                   np.eye(3), np.array([(x1 - x0) / 2, 0.6, 0.02]), 0.6))
        self._static = None  # the fixed scene's layer, cast on first use

    def _static_layer(self):
        """The fixed scene (static primitives, then the floor) cast once: indices 0..S."""
        if self._static is None:
            prims = [_to_camera(p, self._T_cw) for p in self.static]
            # the floor z = FLOOR_Z as a plane in the camera frame: n_c . x = offset
            R, t = self._T_cw[:3, :3], self._T_cw[:3, 3]
            n_c = R @ np.array([0.0, 0.0, 1.0])
            prims.append(Plane(-n_c, float(-(n_c @ t) - FLOOR_Z), 0.3))
            self._static = render_layer(prims, self.camera.intrinsics, self._rays)
        return self._static

    def render_background(self, n: int = 5, rng: np.random.Generator | None = None) -> list[np.ndarray]:
        """Depth images of the scene without the operator (to learn a background model)."""
        rng = rng or np.random.default_rng(1)
        depth, cos_i, _ = finish(self._static_layer())
        return [apply_noise(depth, cos_i, self.config.noise, rng) for _ in range(n)]

    def render(self, operator: Operator, pose: BodyPose, stamp_ns: int = 0,
               rng: np.random.Generator | None = None,
               moving: list[Primitive] | None = None) -> RenderedFrame:
        """Depth + amplitude of the scene with `operator` in `pose`, plus ground truth;
        `moving`: world primitives of this frame only (the robot arm), labelled "robot".
        """
        rng = rng or np.random.default_rng(0)
        body, truths, labels = operator.primitives(pose)
        moving = moving or []
        labels = ["table"] * len(self.static) + ["floor"] + labels + ["robot"] * len(moving)
        prims = [_to_camera(p, self._T_cw) for p in body + moving]
        k = self.camera.intrinsics
        depth, cos_i, index = finish(render_layer(prims, k, self._rays, self._static_layer(),
                                                  first_index=len(self.static) + 1))
        noisy = apply_noise(depth, cos_i, self.config.noise, rng)
        with np.errstate(divide="ignore"):
            amp = np.where(depth > 0, cos_i / np.maximum(depth, 0.1) ** 2, 0).astype(np.float32)
        amp = apply_amplitude_noise(amp, depth, noisy, self.config.noise, rng)
        seen = np.bincount(index.ravel() + 1, minlength=len(labels) + 1)[1:]  # pixels per primitive
        visible = {s: float(sum(n for n, lab in zip(seen, labels) if lab == f"hand_{s}"))
                   for s in ("left", "right")}
        frame = DepthFrame(noisy, k, self.camera.T_world_camera.copy(), stamp_ns, amp,
                           source="synthetic")
        return RenderedFrame(frame, truths, visible, index, labels)
