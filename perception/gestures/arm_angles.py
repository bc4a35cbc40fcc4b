"""The 4 arm angles of the arm-gesture seed from 3D shoulder, elbow and wrist points.

The inverse of `perception.synthetic.human.arm_dh`: in the torso frame (x forward, y to
the operator's left, z up), the upper arm direction u = (sin q1 cos q2,
sin q2, -cos q1 cos q2) gives flexion q1 and abduction q2; the elbow angle q4
is the angle between upper arm and forearm; the humeral rotation q3 is the
azimuth of the forearm about the upper arm. The right arm is mirrored (q2 and
q3 change sign), as in the model. Torso yaw is the heading of the shoulder line.
"""

from __future__ import annotations

import numpy as np


def torso_frame(shoulder_left: np.ndarray, shoulder_right: np.ndarray,
                up: np.ndarray = np.array([0.0, 0.0, 1.0])) -> np.ndarray:
    """Rotation (columns x forward, y left, z up) of the torso from the two shoulders."""
    return torso_frames(np.asarray(shoulder_left, dtype=float)[None],
                        np.asarray(shoulder_right, dtype=float)[None], up)[0]


def arm_angles(shoulder, elbow, wrist, R_torso: np.ndarray, side: str) -> np.ndarray:
    """(q1 flexion, q2 abduction, q3 rotation, q4 elbow) [rad] of one arm."""
    s, e, w = (np.asarray(v, dtype=float)[None] for v in (shoulder, elbow, wrist))
    return arm_angles_batch(s, e, w, np.asarray(R_torso, dtype=float)[None], side)[0]


def torso_frames(shoulder_left: np.ndarray, shoulder_right: np.ndarray,
                 up: np.ndarray = np.array([0.0, 0.0, 1.0])) -> np.ndarray:
    """`torso_frame` of every frame at once: (n, 3) shoulders in, (n, 3, 3) rotations out
    (columns x forward, y left, z up; y = (0, 1, 0) where the shoulders coincide).
    """
    up = np.asarray(up, dtype=float) / np.linalg.norm(up)
    y = np.asarray(shoulder_left, dtype=float) - np.asarray(shoulder_right, dtype=float)
    y = y - (y @ up)[:, None] * up
    n = np.linalg.norm(y, axis=1)
    ok = n > 1e-9
    y = np.where(ok[:, None], y / np.where(ok, n, 1.0)[:, None], np.array([0.0, 1.0, 0.0]))
    x = np.cross(y, up)
    return np.stack([x, y, np.broadcast_to(up, x.shape)], axis=2)


def arm_angles_batch(shoulder: np.ndarray, elbow: np.ndarray, wrist: np.ndarray,
                     R_torso: np.ndarray, side: str) -> np.ndarray:
    """`arm_angles` of every frame at once: (n, 3) points and (n, 3, 3) torso rotations in,
    (n, 4) angles out (zeros where a segment has no length). In the torso frame the upper
    arm u gives flexion and abduction, the angle between u and the forearm f the elbow,
    and f's azimuth after flexion and abduction the humeral rotation.
    """
    s, e, w = (np.asarray(v, dtype=float) for v in (shoulder, elbow, wrist))
    u = np.einsum("nji,nj->ni", R_torso, e - s)  # R^T (e - s)
    f = np.einsum("nji,nj->ni", R_torso, w - e)
    nu, nf = np.linalg.norm(u, axis=1), np.linalg.norm(f, axis=1)
    ok = (nu >= 1e-6) & (nf >= 1e-6)
    u = u / np.where(ok, nu, 1.0)[:, None]
    f = f / np.where(ok, nf, 1.0)[:, None]
    q2 = np.arcsin(np.clip(u[:, 1], -1, 1))
    q1 = np.arctan2(u[:, 0], -u[:, 2])
    q4 = np.arccos(np.clip(np.sum(u * f, axis=1), -1, 1))
    c1, s1, c2, s2 = np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2)
    # fa = (Ry(-q1) Rx(q2))^T f = Rx^T (Ry^T f)
    g = np.stack([c1 * f[:, 0] + s1 * f[:, 2], f[:, 1], -s1 * f[:, 0] + c1 * f[:, 2]], axis=1)
    fa0 = g[:, 0]
    fa1 = c2 * g[:, 1] + s2 * g[:, 2]
    q3 = np.where(np.sin(q4) > 1e-3, np.arctan2(fa1, fa0), 0.0)
    q = np.stack([q1, q2, q3, q4], axis=1)
    if side == "right":
        q[:, 1:3] *= -1
    q[~ok] = 0.0
    return q


def torso_yaw(R_torso: np.ndarray) -> float:
    """Heading [rad] of the torso's forward axis about world z."""
    return float(np.arctan2(R_torso[1, 0], R_torso[0, 0]))
