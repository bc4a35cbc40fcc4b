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
| 24 | 26 | lowered to rest (still a fist), then idle, the hand hanging open | stay |
| 26 | 29.8 | points at the table (the arm straightens toward a spot; the hand closed, as a pointing hand) | move the TCP 15 cm above the spot where the ray meets the table |
| 29.8 | 31 | retracted to rest, idle | stay |
| 31 | 34.4 | waves hello (open palm at head height, the forearm swinging) | go home |
| 34.4 | 36 | idle | stay |
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.human import ArmPose, BodyPose, Operator
from perception.poses import face_pronation
from perception.scene import FLOOR_Z, Camera
from perception.scripts import OPERATOR_X

DURATION_S = 36.0
PERCEPTION_DOWN = (18.5, 19.1)  # [s] the perception node is gone
EVENTS = [  # (time, event, expected reaction)
    (0.0, "palm", "engage"), (12.0, "fist", "hold"), (14.0, "palm", "engage"),
    (15.5, "hand_lost", "stop"), (17.0, "palm", "engage"),
    (PERCEPTION_DOWN[0], "perception_restart", "stop"), (PERCEPTION_DOWN[1], "palm", "engage"),
    (22.0, "fist", "hold"), (26.0, "pointing", "point"), (31.0, "hello", "home"),
]
REST = np.array([0.05, 0.12, 0.0, 0.25])  # the arm hanging (as gesture_motion's rest)
POINT = np.array([1.05, 0.0, 0.0, 0.05])  # straight, down toward the table
HELLO = np.array([0.55, 1.0, 0.0, 1.55])  # upper arm out, forearm up
WAVE_HZ, WAVE_RAD = 2.0, 0.5
GESTURE_PHASES = {"pointing": (26.8, 29.0), "hello": (31.7, 33.7)}  # the strokes [s]


def _min_jerk(a: float) -> float:
    a = min(max(a, 0.0), 1.0)
    return 10 * a ** 3 - 15 * a ** 4 + 6 * a ** 5


def _between(q0: np.ndarray, q1: np.ndarray, t: float, t0: float, t1: float) -> np.ndarray:
    return q0 + _min_jerk((t - t0) / (t1 - t0)) * (q1 - q0)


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
    if u < 24.0:
        return base + np.array([0.05, 0, 0, 0]), "fist", "hold", True
    hold = base + np.array([0.05, 0, 0, 0])
    if u < 24.8:  # lowered as a fist: an open palm at chest height would engage
        return _between(hold, REST, u, 24.0, 24.8), "fist", "lower", True
    if u < 26.0:
        return REST.copy(), "palm", "idle", True
    if u < 26.8:
        return _between(REST, POINT, u, 26.0, 26.8), "fist", "preparation", True
    if u < 29.0:
        return POINT.copy(), "fist", "pointing", True
    if u < 29.8:
        return _between(POINT, REST, u, 29.0, 29.8), "palm", "retraction", True
    if u < 31.0:
        return REST.copy(), "palm", "idle", True
    if u < 31.7:
        return _between(REST, HELLO, u, 31.0, 31.7), "palm", "preparation", True
    if u < 33.7:
        w = WAVE_RAD * np.sin(2 * np.pi * WAVE_HZ * (u - 31.7))
        return HELLO + np.array([0.0, 0.0, w, 0.0]), "palm", "hello", True
    if u < 34.4:
        return _between(HELLO, REST, u, 33.7, 34.4), "palm", "retraction", True
    return REST.copy(), "palm", "idle", True


def moment(t: float, op: Operator, camera: Camera) -> Moment:
    """The scripted operator at time t [s]."""
    q, posture, phase, in_view = _arm(t)
    if PERCEPTION_DOWN[0] <= t < PERCEPTION_DOWN[1]:
        phase = "perception_down"
    rest = ArmPose(np.array([0.1, 0.15, 0.0, 0.3]), 0.0, "palm")
    pose = BodyPose(np.array([OPERATOR_X, 0.0, FLOOR_Z]), np.pi, 0.0, rest, ArmPose(q, 0.0, posture))
    pose.right.pronation = face_pronation(op, pose, "right", camera.T_world_camera[:3, 3])
    return Moment(pose, posture, phase, in_view)
