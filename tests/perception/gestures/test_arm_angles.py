"""The arm-gesture seed's 4 angles invert the body model."""

from __future__ import annotations

import numpy as np

from perception.gestures.arm_angles import arm_angles, arm_angles_batch, torso_frame, torso_frames
from perception.synthetic.human import Anthropometry, ArmPose, BodyPose, Operator


def test_arm_angles_invert_the_body_model_for_any_pose_and_heading():
    """Per frame and for all frames at once (the recordings' path), against the angles the
    renderer posed the body with."""
    rng = np.random.default_rng(0)
    op = Operator(Anthropometry(1.7))
    truth, points = {"left": [], "right": []}, []
    for _ in range(200):
        ql = np.array([rng.uniform(-0.3, 2.3), rng.uniform(0, 1.3), rng.uniform(-0.6, 0.6),
                       rng.uniform(0.2, 1.9)])
        qr = np.array([rng.uniform(-0.3, 2.3), rng.uniform(0, 1.3), rng.uniform(-0.6, 0.6),
                       rng.uniform(0.2, 1.9)])
        pose = BodyPose(np.array([2.0, 0.0, 0.0]), rng.uniform(-3, 3), rng.uniform(-0.3, 0.3),
                        ArmPose(ql), ArmPose(qr))
        _, t, _ = op.primitives(pose)
        R = torso_frame(t["left"].shoulder, t["right"].shoulder)
        for side, q in (("left", ql), ("right", qr)):
            est = arm_angles(t[side].shoulder, t[side].elbow, t[side].wrist, R, side)
            np.testing.assert_allclose(est, q, atol=1e-9)
            truth[side].append(q)
        points.append(t)
    R = torso_frames(np.array([t["left"].shoulder for t in points]),
                     np.array([t["right"].shoulder for t in points]))
    for side in ("left", "right"):
        est = arm_angles_batch(*(np.array([getattr(t[side], j) for t in points])
                                 for j in ("shoulder", "elbow", "wrist")), R, side)
        np.testing.assert_allclose(est, np.array(truth[side]), atol=1e-9)
