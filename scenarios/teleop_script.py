"""The default teleop session: what the operator does, second by second.

| from [s] | to [s] | the right hand | what the robot must do |
| --- | --- | --- | --- |
| 0 | 2 | rises, open palm toward the camera | engage after 3 palms |
| 2 | 10 | a slow loop in front of the chest (~0.1 m/s) | follow (scaled) |
| 10 | 12 | a fast side-to-side sweep (peak ~0.5 m/s) | follow |
| 12 | 14 | fist, and the fist moves | hold: decelerate and stay |
| 14 | 15.5 | open palm, moves | re-engage, follow |
| 15.5 | 17 | raised out of view (hand lost) | stop smoothly, status stale_input |
| 17 | 18.5 | back in view, open palm | resume on the fresh palm |
| 18.5 | 19.1 | perception restarts (no frames, liveliness lost) | stop (perception_lost) |
| 19.1 | 22 | open palm, moves | resume on a fresh palm, follow |
| 22 | 24 | fist | hold |
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.human import ArmPose, BodyPose, Operator
from perception.poses import face_pronation
from perception.scene import FLOOR_Z, Camera
from perception.scripts import OPERATOR_X

DURATION_S = 24.0
PERCEPTION_DOWN = (18.5, 19.1)  # [s] the perception node is gone
EVENTS = [  # (time, event, expected reaction)
    (0.0, "palm", "engage"), (12.0, "fist", "hold"), (14.0, "palm", "engage"),
    (15.5, "hand_lost", "stop"), (17.0, "palm", "engage"),
    (PERCEPTION_DOWN[0], "perception_restart", "stop"), (PERCEPTION_DOWN[1], "palm", "engage"),
    (22.0, "fist", "hold"),
]


@dataclass(frozen=True)
class Moment:
    """The operator at one instant."""

    pose: BodyPose
    posture: str  # right hand
    phase: str
    hand_in_view: bool


def _arm(u: float) -> tuple[np.ndarray, str, str, bool]:
    base = np.array([0.8, 0.25, 0.0, 1.3])
    if u < 2.0:
        a = u / 2.0
        return np.array([0.1 + 0.7 * a, 0.2 + 0.05 * a, 0.0, 0.3 + 1.0 * a]), "palm", "raise", True
    if u < 10.0:
        w = 2 * np.pi * (u - 2.0) / 8.0
        return base + np.array([0.25 * np.sin(w), 0.25 * (np.cos(w) - 1), 0, 0]), "palm", "follow", True
    if u < 12.0:
        w = 2 * np.pi * 0.8 * (u - 10.0)
        return base + np.array([0, 0.3 * np.sin(w), 0, 0]), "palm", "follow_fast", True
    if u < 14.0:
        return base + np.array([0.15 * np.sin(np.pi * (u - 12.0)), 0, 0, 0]), "fist", "hold", True
    if u < 15.5:
        return base + np.array([-0.1 * (u - 14.0), 0, 0, 0]), "palm", "follow", True
    if u < 17.0:
        a = min(1.0, (u - 15.5) / 0.4) if u < 16.6 else max(0.0, (17.0 - u) / 0.4)
        q = base + np.array([-0.15, 0, 0, 0]) + a * np.array([1.5, 0, 0, -1.0])
        return q, "palm", "hand_lost", a < 0.35
    if u < 22.0:
        w = 2 * np.pi * (u - 17.0) / 10.0
        return base + np.array([-0.15 + 0.2 * np.sin(w), 0.15 * np.sin(2 * w), 0, 0]), "palm", \
            "follow", True
    return base + np.array([0.05, 0, 0, 0]), "fist", "hold", True


def moment(t: float, op: Operator, camera: Camera) -> Moment:
    """The scripted operator at time t [s]."""
    q, posture, phase, in_view = _arm(t)
    if PERCEPTION_DOWN[0] <= t < PERCEPTION_DOWN[1]:
        phase = "perception_down"
    rest = ArmPose(np.array([0.1, 0.15, 0.0, 0.3]), 0.0, "palm")
    pose = BodyPose(np.array([OPERATOR_X, 0.0, FLOOR_Z]), np.pi, 0.0, rest, ArmPose(q, 0.0, posture))
    pose.right.pronation = face_pronation(op, pose, "right", camera.T_world_camera[:3, 3])
    return Moment(pose, posture, phase, in_view)
