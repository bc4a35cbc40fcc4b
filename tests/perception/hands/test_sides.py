"""Left and right: the previous frame's hands win, else the side of the body."""

from __future__ import annotations

import numpy as np

from perception.hands import Hand
from perception.hands.sides import assign_sides

HEAD, RIGHT = np.zeros(3), np.array([1.0, 0.0, 0.0])


def _hand(x, z=1.5):
    return Hand("", True, p_camera=np.array([x, 0.0, z]))


def test_without_a_previous_frame_each_hand_takes_its_side_of_the_body():
    out, prev = assign_sides([_hand(0.3), _hand(-0.2)], {}, HEAD, RIGHT, 0.35)
    assert out["right"].p_camera[0] == 0.3 and out["left"].p_camera[0] == -0.2
    assert set(prev) == {"left", "right"}
    out, _ = assign_sides([_hand(0.1), _hand(0.4)], {}, HEAD, RIGHT, 0.35)  # both on the right
    assert out["right"].p_camera[0] == 0.4 and out["left"].p_camera[0] == 0.1


def test_hands_that_crossed_keep_their_sides_while_they_move_little():
    prev = {"left": np.array([0.05, 0.0, 1.5]), "right": np.array([-0.05, 0.0, 1.5])}
    out, _ = assign_sides([_hand(0.1), _hand(-0.1)], prev, HEAD, RIGHT, 0.35)
    assert out["left"].p_camera[0] == 0.1 and out["right"].p_camera[0] == -0.1
    # a jump beyond the association radius: back to the body's sides
    out, _ = assign_sides([_hand(0.9)], {"left": np.array([-0.5, 0.0, 1.5])}, HEAD, RIGHT, 0.35)
    assert out["right"].detected and not out["left"].detected
