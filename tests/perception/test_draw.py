"""The picture of a tracked frame: each found hand's pixels tinted in its side's colour."""

from __future__ import annotations

import numpy as np

from perception.draw import COLOURS, depth_to_bgr, draw_result
from perception.hands import HandTracker
from perception.synthetic.noise import TofNoise
from perception.synthetic.scene import Camera, SceneConfig, SceneRenderer
from perception.synthetic.scripts import OPERATOR_X, default_operator, teleop_pose


def test_hands_are_drawn_where_the_tracker_found_them_at_the_scale_asked():
    cam = Camera.front("224x171", operator_x=OPERATOR_X)
    op = default_operator()
    rf = SceneRenderer(cam, SceneConfig(noise=TofNoise())).render(
        op, teleop_pose(4.0, op, cam).pose, 0, np.random.default_rng(0))
    res = HandTracker().update(rf.frame)
    found = [s for s, h in res.hands.items() if h.detected]
    assert found
    img = draw_result(rf.frame, res, scale=2)
    h, w = rf.frame.depth.shape
    assert img.shape == (2 * h, 2 * w, 3) and img.dtype == np.uint8
    plain = depth_to_bgr(rf.frame.depth)
    for side in found:
        rr, cc = res.hands[side].pixels
        tinted = img[2 * rr, 2 * cc].astype(int) - plain[rr, cc].astype(int)
        # the tint moves each pixel halfway toward the side's colour
        toward = np.array(COLOURS[side]) - plain[rr, cc].astype(int)
        assert np.mean(np.sign(tinted) == np.sign(toward)) > 0.8
