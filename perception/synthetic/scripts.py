"""Scripted synthetic operators: a teleop session in front of the robot-side ToF camera.

`teleop_pose(t)` gives the body pose and ground truth at time t [s] of the
default session: the operator stands 1.6 m from the camera, raises the right
hand with the palm toward the camera (engage), moves it in a slow loop,
closes the fist (hold), opens again, and so on. Frame labels come with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.synthetic.human import Anthropometry, ArmPose, BodyPose, Operator
from perception.synthetic.poses import face_pronation
from perception.synthetic.scene import FLOOR_Z, Camera

OPERATOR_X = 1.85  # [m] world x of the operator (camera at x = 0.25: 1.6 m away)


@dataclass(frozen=True)
class ScriptFrame:
    """One scripted instant."""

    t_s: float
    pose: BodyPose
    posture: str  # of the right hand
    label: str  # what the operator is doing


def teleop_pose(t: float, op: Operator, camera: Camera, period_s: float = 20.0) -> ScriptFrame:
    """The default teleop session at time t (it repeats every `period_s`)."""
    u = t % period_s
    rest = ArmPose(np.array([0.1, 0.15, 0.0, 0.3]), 0.0, "palm")
    if u < 2.0:  # arm rising to the engage pose
        a = u / 2.0
        right = ArmPose(np.array([0.1 + 0.7 * a, 0.2, 0.0, 0.3 + 1.0 * a]), 0.0, "palm")
        label = "raise"
    else:
        w = 2 * np.pi * (u - 2.0) / 8.0  # a loop of the hand in 8 s
        q = np.array([0.8 + 0.25 * np.sin(w), 0.25 + 0.25 * np.cos(w), 0.0, 1.3])
        fist = 10.0 <= u < 13.0 or 16.0 <= u < 17.0
        right = ArmPose(q, 0.0, "fist" if fist else "palm")
        label = "hold" if fist else "follow"
    pose = BodyPose(np.array([OPERATOR_X, 0.0, FLOOR_Z]), np.pi, 0.0, rest, right)
    eye = camera.T_world_camera[:3, 3]
    pose.right.pronation = face_pronation(op, pose, "right", eye)
    return ScriptFrame(t, pose, pose.right.posture, label)


def default_operator() -> Operator:
    """The operator of the default scripts."""
    return Operator(Anthropometry(1.75))
