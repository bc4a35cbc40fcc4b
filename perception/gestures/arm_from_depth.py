"""The arm-gesture seed's 4 angles from one front-view depth frame, and the pointing ray.

The tracker gives the head and the hand; the arm between them follows from
the body's proportions (Drillis-Contini, as in `perception.synthetic.human`), scaled
by the height the head is seen at. The tracker's head point is on the face
(the surface the camera sees), 0.94 H above the floor; the shoulder lies
0.12 H below it, 0.064 H behind it (half a head) and 0.13 H to the side
(across the operator's facing; offsets measured on the body model). The upper
arm is 0.186 H, the forearm plus half the hand 0.2 H. The elbow is the
two-link solution from shoulder to hand that hangs lowest (arms bend with
the elbow down); a hand out of reach stretches the arm straight toward it. Then
`arm_angles.arm_angles` gives q1..q4. The pointing ray runs from the
shoulder through the hand.
"""

from __future__ import annotations

import numpy as np

from bridge.geometry import ray_plane  # noqa: F401 - re-exported for perception users
from perception.body import (
    FOREARM,
    HALF_HAND,
    HEAD_POINT_HEIGHT,
    HEAD_TO_SHOULDER_BACK,
    HEAD_TO_SHOULDER_DOWN,
    SHOULDER_HALF_WIDTH,
    UPPER_ARM,
)
from perception.gestures.arm_angles import arm_angles

FOREARM_TO_HAND_CENTRE = FOREARM + HALF_HAND


def body_frame(facing_world: np.ndarray) -> np.ndarray:
    """Rotation (columns x forward, y left, z up) of an operator facing `facing_world`."""
    x = np.array([facing_world[0], facing_world[1], 0.0], dtype=float)
    x /= np.linalg.norm(x)
    z = np.array([0.0, 0.0, 1.0])
    return np.column_stack([x, np.cross(z, x), z])


def shoulder_from_head(head_world: np.ndarray, floor_z: float, R_body: np.ndarray,
                       side: str) -> tuple[np.ndarray, float]:
    """(shoulder position, height H) from the tracked head point [m], world frame."""
    H = float(head_world[2] - floor_z) / HEAD_POINT_HEIGHT
    sy = 1.0 if side == "left" else -1.0
    return (np.asarray(head_world, float) - HEAD_TO_SHOULDER_DOWN * H * R_body[:, 2]
            - HEAD_TO_SHOULDER_BACK * H * R_body[:, 0] + sy * SHOULDER_HALF_WIDTH * H * R_body[:, 1]), H


def elbow_between(shoulder: np.ndarray, hand: np.ndarray, H: float) -> np.ndarray:
    """The lowest elbow joining shoulder and hand with the operator's segment lengths."""
    a, b = UPPER_ARM * H, FOREARM_TO_HAND_CENTRE * H
    d_vec = hand - shoulder
    d = float(np.linalg.norm(d_vec))
    if d < 1e-6:
        return shoulder + np.array([0.0, 0.0, -a])
    u = d_vec / d
    if d >= a + b:  # out of reach: the arm straight toward the hand
        return shoulder + u * a
    d = max(d, abs(a - b) + 1e-6)
    x = (d * d + a * a - b * b) / (2 * d)  # along u from the shoulder
    r = np.sqrt(max(a * a - x * x, 0.0))  # circle radius
    down = np.array([0.0, 0.0, -1.0]) - (np.array([0.0, 0.0, -1.0]) @ u) * u
    n = np.linalg.norm(down)
    if n < 1e-6:  # shoulder and hand on a vertical: any horizontal bend
        down = np.cross(u, [0.0, 1.0, 0.0])
        n = max(float(np.linalg.norm(down)), 1e-9)
    down = down / n
    return shoulder + x * u + r * down


def arm_from_depth(head_world: np.ndarray, hand_world: np.ndarray, facing_world: np.ndarray,
                   floor_z: float, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q1..q4 [rad], shoulder, elbow) of one arm from the tracked head and hand centre."""
    R = body_frame(facing_world)
    shoulder, H = shoulder_from_head(head_world, floor_z, R, side)
    elbow = elbow_between(shoulder, np.asarray(hand_world, float), H)
    q = arm_angles(shoulder, elbow, hand_world, R, side)
    return q, shoulder, elbow


def pointing_ray(shoulder: np.ndarray, hand: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(origin, unit direction) of the ray from the shoulder through the hand, world frame."""
    d = np.asarray(hand, float) - np.asarray(shoulder, float)
    return np.asarray(hand, float), d / max(np.linalg.norm(d), 1e-9)
