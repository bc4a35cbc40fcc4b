"""The body's proportions are Drillis and Contini's, and the head-relative shoulder rule
finds the synthetic body's shoulders."""

from __future__ import annotations

import numpy as np
import pytest

from perception import body
from perception.gestures.arm_from_depth import body_frame, shoulder_from_head
from perception.synthetic.human import Anthropometry, ArmPose, BodyPose, Operator


def test_segment_ratios_are_the_published_ones():
    """Drillis & Contini (1966), as fractions of the height."""
    assert (body.UPPER_ARM, body.FOREARM, body.HAND) == (0.186, 0.146, 0.108)
    assert 2 * body.SHOULDER_HALF_WIDTH == pytest.approx(0.259)
    assert (body.SHOULDER_HEIGHT, body.HIP_HEIGHT) == (0.818, 0.53)


@pytest.mark.parametrize("height,heading", [(1.55, 0.0), (1.75, 2.0), (1.95, -1.0)])
def test_the_shoulders_lie_where_the_head_point_says_on_the_rendered_body(height, heading):
    op = Operator(Anthropometry(height))
    pose = BodyPose(np.array([2.0, 0.3, 0.0]), heading, 0.0, ArmPose(np.zeros(4)), ArmPose(np.zeros(4)))
    _, truth, _ = op.primitives(pose)
    facing = np.array([np.cos(heading), np.sin(heading), 0.0])
    # the head point a camera in front sees: the face, HEAD_POINT_HEIGHT of the height up
    head = np.array([2.0, 0.3, 0.0]) + 0.064 * height * facing + [0, 0, body.HEAD_POINT_HEIGHT * height]
    for side in ("left", "right"):
        est, H = shoulder_from_head(head, 0.0, body_frame(facing), side)
        assert H == pytest.approx(height)
        assert np.linalg.norm(est - truth[side].shoulder) < 0.03 * height
