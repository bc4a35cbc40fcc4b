"""The scripted teleop session follows its own table: palms where it says palm, the
perception gap where it says so, the hand out of view when it is raised away."""

from __future__ import annotations

import numpy as np

from perception.synthetic.scene import Camera
from perception.synthetic.scripts import OPERATOR_X, default_operator
from scenarios.teleop import script


def test_the_moments_follow_the_events_table():
    cam, op = Camera.front("224x171", operator_x=OPERATOR_X), default_operator()
    assert script.DURATION_S >= max(t for t, *_ in script.EVENTS)
    lo, hi = script.PERCEPTION_DOWN
    assert script.moment((lo + hi) / 2, op, cam).phase == "perception_down"
    first = script.moment(0.5, op, cam)
    assert first.posture == "palm" and first.hand_in_view
    assert any(not script.moment(t, op, cam).hand_in_view for t in np.arange(15.5, 17.0, 0.1))
    assert {script.moment(t, op, cam).posture for t in np.arange(12.2, 13.8, 0.2)} == {"fist"}
