"""A part cut off from the body: its hand is the end farthest from both shoulders."""

from __future__ import annotations

import numpy as np

from perception.hands.choice import far_end


def test_a_forearm_raised_before_the_upper_arm_ends_at_the_hand_not_the_elbow():
    head = np.array([0.0, -0.1, 2.0])  # camera frame: y down, z away
    up, right = np.array([0.0, -1.0, 0.0]), np.array([1.0, 0.0, 0.0])
    height = 1.75
    shoulder = head - 0.12 * height * up + 0.13 * height * right
    # a forearm cut off by the depth jump: from the elbow, nearest the camera, up to the hand
    elbow = shoulder + np.array([0.05, 0.05, -0.3])
    hand = elbow + np.array([0.0, -0.3, 0.02])
    pts = np.linspace(elbow, hand, 12)
    nodes = np.arange(len(pts))[::-1]
    assert far_end(pts, nodes, head, up, right, height) == nodes[-1]  # the hand's node, not the elbow's
