"""Random operator poses for perception training and evaluation (front and top views).

Each sample draws an operator (height 1.55-1.95 m, limb and girth scales),
a distance to the camera (front: 1.2-2.5 m), a turn of the body (+-45 deg),
arm angles over the reachable range, a posture per hand, and a pronation that
turns the hand toward the camera within +-50 deg (people show the palm to a
camera they steer with; edge-on hands are part of the spread).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.synthetic.human import Anthropometry, ArmPose, BodyPose, Operator
from perception.synthetic.scene import FLOOR_Z, Camera


def face_pronation(op: Operator, pose: BodyPose, side: str, eye_world: np.ndarray) -> float:
    """The pronation [rad] that turns `side`'s palm normal toward `eye_world`."""
    _, truths, _ = op.primitives(pose)
    t = truths[side]
    arm = pose.left if side == "left" else pose.right
    R = t.rotation
    # rotation about x: z(psi) = cos(psi - psi0) z0 + sin(psi - psi0) y0 with (y, z) at psi0
    v = eye_world - t.centre
    v -= (v @ R[:, 0]) * R[:, 0]
    extra = np.arctan2(v @ R[:, 1], v @ R[:, 2])
    return float(arm.pronation + extra)


@dataclass(frozen=True)
class PoseSample:
    """One random scene: who, where, how."""

    operator: Operator
    pose: BodyPose
    camera: Camera


def sample_front(rng: np.random.Generator, resolution: str, operator: Operator | None = None,
                 distance: tuple[float, float] = (1.2, 2.5), turn_deg: float = 45.0) -> PoseSample:
    """A front-camera scene (the ToF seed's set-up)."""
    op = operator or Operator(Anthropometry.random(rng))
    dist = float(rng.uniform(*distance))
    cam_x = 0.25
    x = cam_x + dist
    # aim the camera at the chest of an average operator at that distance
    cam = Camera.front(resolution, operator_x=x, height=1.3, look_at_z=1.15)
    heading = np.pi + np.radians(rng.uniform(-turn_deg, turn_deg))

    def arm() -> ArmPose:
        q = np.array([rng.uniform(-0.2, 2.3), rng.uniform(0.0, 1.3), rng.uniform(-0.6, 0.6),
                      rng.uniform(0.0, 1.9)])
        return ArmPose(q, 0.0, "palm" if rng.random() < 0.5 else "fist")

    pose = BodyPose(np.array([x, rng.uniform(-0.15, 0.15), FLOOR_Z]), heading,
                    float(rng.uniform(-0.2, 0.2)), arm(), arm())
    eye = cam.T_world_camera[:3, 3]
    for side in ("left", "right"):
        a = pose.left if side == "left" else pose.right
        a.pronation = face_pronation(op, pose, side, eye) + float(np.radians(rng.uniform(-50, 50)))
    return PoseSample(op, pose, cam)


def torso_distance(op: Operator, pose: BodyPose, p: np.ndarray) -> float:
    """Distance [m] from a point to the torso's surface (negative inside)."""
    prims, _, labels = op.primitives(pose)
    best = np.inf
    for prim, lab in zip(prims, labels):
        if lab != "torso":
            continue
        a, b, r = prim.a, prim.b, prim.r
        s = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
        best = min(best, float(np.linalg.norm(p - (a + s * (b - a))) - r))
    return best
