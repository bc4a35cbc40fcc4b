"""Shoulder, elbow and arm angles from a tracked front-view frame, against the body model."""

from __future__ import annotations

import numpy as np

from perception.gestures.arm_from_depth import arm_from_depth, elbow_between, ray_plane
from perception.hands import HandTracker
from perception.synthetic.human import Anthropometry, ArmPose, BodyPose, Operator
from perception.synthetic.poses import face_pronation
from perception.synthetic.scene import FLOOR_Z, Camera, SceneRenderer
from perception.synthetic.scripts import OPERATOR_X


def test_elbow_has_the_segment_lengths_and_hangs_low():
    s, h, H = np.zeros(3), np.array([0.3, 0.0, 0.1]), 1.75
    e = elbow_between(s, h, H)
    assert abs(np.linalg.norm(e - s) - 0.186 * H) < 1e-9
    assert abs(np.linalg.norm(h - e) - 0.2 * H) < 1e-9
    assert e[2] < min(s[2], h[2])  # below the line shoulder-hand


def test_ray_meets_the_table_plane():
    p = ray_plane(np.array([1.5, 0.0, 0.5]), np.array([-1.0, 0.0, -1.0]) / np.sqrt(2))
    np.testing.assert_allclose(p, [1.0, 0.0, 0.0], atol=1e-12)
    assert ray_plane(np.zeros(3), np.array([0.0, 0.0, 1.0])) is None


def test_shoulder_from_the_tracked_head_lies_near_the_true_shoulder():
    rng = np.random.default_rng(4)
    cam = Camera.front("224x171", operator_x=OPERATOR_X)
    ren = SceneRenderer(cam)
    errs = []
    for i in range(12):
        op = Operator(Anthropometry.random(rng))
        q = np.array([rng.uniform(0.2, 1.3), rng.uniform(0.1, 0.6), 0.0, rng.uniform(0.1, 1.2)])
        pose = BodyPose(np.array([OPERATOR_X, 0.0, FLOOR_Z]), np.pi, 0.0,
                        ArmPose(np.array([0.05, 0.12, 0.0, 0.25])), ArmPose(q))
        pose.right.pronation = face_pronation(op, pose, "right", cam.T_world_camera[:3, 3])
        rf = ren.render(op, pose, rng=rng)
        res = HandTracker().update(rf.frame)
        if res.head_world is None or not res.hands["right"].detected:
            continue
        _, shoulder, _ = arm_from_depth(res.head_world, res.hands["right"].p_world,
                                        np.array([-1.0, 0.0, 0.0]), FLOOR_Z, "right")
        errs.append(np.linalg.norm(shoulder - rf.hands["right"].shoulder))
    assert len(errs) >= 10
    assert np.median(errs) < 0.05
