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
| 29.8 | 31 | retracted to rest (the hand still closed), idle, the hand hanging open | stay |
| 31 | 34.4 | waves hello (open palm at head height, the forearm swinging) | go home |
| 34.4 | 36 | idle | stay |
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.synthetic.human import ArmPose, BodyPose, Operator
from perception.synthetic.poses import face_pronation
from perception.synthetic.scene import FLOOR_Z, Camera
from perception.synthetic.scripts import OPERATOR_X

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
_HOLD = np.array([0.85, 0.25, 0.0, 1.3])  # where the fist of 22-24 s holds
_GESTURES = [  # (until [s], from, to (None: stay, "wave": swing q3), right hand, phase)
    (24.8, _HOLD, REST, "fist", "lower"),  # as a fist: an open palm at chest height would engage
    (26.0, REST, None, "palm", "idle"),
    (26.8, REST, POINT, "fist", "preparation"),  # the hand closed, as a pointing hand
    (29.0, POINT, None, "fist", "pointing"),
    (29.8, POINT, REST, "fist", "retraction"),  # still closed: it opens hanging, at rest
    (31.0, REST, None, "palm", "idle"),
    (31.7, REST, HELLO, "palm", "preparation"),
    (33.7, HELLO, "wave", "palm", "hello"),
    (34.4, HELLO, REST, "palm", "retraction"),
]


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
    return _gesture_part(u)


def _gesture_part(u: float) -> tuple[np.ndarray, str, str, bool]:
    """From 24 s: lower the arm, point, wave (each phase from the end of the previous one)."""
    t0 = 24.0
    for t1, q_from, q_to, posture, phase in _GESTURES:
        if u < t1:
            if q_to is None:
                return q_from.copy(), posture, phase, True
            if isinstance(q_to, str):  # "wave"
                w = WAVE_RAD * np.sin(2 * np.pi * WAVE_HZ * (u - t0))
                return q_from + np.array([0.0, 0.0, w, 0.0]), posture, phase, True
            return _between(q_from, q_to, u, t0, t1), posture, phase, True
        t0 = t1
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
