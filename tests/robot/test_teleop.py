"""The clutch rules of robot/teleop.py, message by message."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from bridge.messages import HandState
from robot.teleop import TeleopConfig, TeleopPolicy

MS = 1_000_000
TCP = pin.SE3(np.diag([1.0, -1.0, -1.0]), np.array([0.6, 0.0, 0.3]))


def hand(seq, centre=(0.0, 0.0, 1.0), posture="palm", detected=True, conf=0.9, t_ms=None):
    t = (seq * 33 if t_ms is None else t_ms) * MS
    return HandState(t, seq, "right", detected, centre, (0.0, 0.0, 0.0, 1.0), posture, conf, conf)


def engage(policy, n=3, centre=(0.0, 0.0, 1.0), start=1):
    out = None
    for i in range(start, start + n):
        out = policy.on_hand(hand(i, centre), i * 33 * MS, TCP)
    return out


def test_engages_only_after_consecutive_palms_and_follows_scaled_displacement():
    pol = TeleopPolicy(TeleopConfig(scale=0.5, engage_frames=3, filter_min_cutoff_hz=0))
    assert pol.on_hand(hand(1), 33 * MS, TCP).action == "none"
    assert pol.on_hand(hand(2, posture="unknown", conf=0.3), 66 * MS, TCP).action == "none"
    engage(pol, 2, start=3)
    assert not pol.engaged  # the unknown frame restarted the count
    d = pol.on_hand(hand(5), 165 * MS, TCP)
    assert pol.engaged and d.action == "target"
    np.testing.assert_allclose(d.target.translation, TCP.translation)  # no jump at engage
    d = pol.on_hand(hand(6, (0.10, -0.04, 1.02)), 198 * MS, TCP)
    np.testing.assert_allclose(d.target.translation - TCP.translation, [0.05, -0.02, 0.01])
    np.testing.assert_allclose(d.target.rotation, TCP.rotation)


def test_fist_holds_and_only_a_fresh_palm_reengages_from_the_new_hand_position():
    pol = TeleopPolicy()
    engage(pol)
    assert pol.on_hand(hand(4, posture="fist"), 132 * MS, TCP).action == "hold"
    assert pol.reason == "fist"
    tcp2 = pin.SE3(TCP.rotation, np.array([0.5, 0.1, 0.4]))
    engage_d = None
    for i in range(5, 8):  # hand moved while disengaged: that motion must not carry over
        engage_d = pol.on_hand(hand(i, (0.3, 0.3, 1.0)), i * 33 * MS, tcp2)
    np.testing.assert_allclose(engage_d.target.translation, tcp2.translation)


@pytest.mark.parametrize("event", ["stale", "perception_lost", "hand_lost", "low_confidence"])
def test_loss_of_input_holds_and_needs_a_fresh_palm(event):
    pol = TeleopPolicy(TeleopConfig(stale_timeout_s=0.15))
    engage(pol)
    t_last = 99 * MS
    if event == "stale":
        assert pol.check(t_last + 140 * MS).action == "none"
        d = pol.check(t_last + 160 * MS)
        assert (d.action, d.reason) == ("hold", "stale_input")
    elif event == "perception_lost":
        assert pol.on_perception_alive(False).action == "hold"
    elif event == "hand_lost":
        assert pol.on_hand(hand(4, detected=False), 132 * MS, TCP).action == "hold"
    else:
        assert pol.on_hand(hand(4, conf=0.2), 132 * MS, TCP).action == "hold"
    assert not pol.engaged
    # one palm (e.g. the old target arriving late) is not enough
    assert pol.on_hand(hand(10), 400 * MS, TCP).action == "none"
    assert not pol.engaged
    engage(pol, 2, start=11)
    assert pol.engaged


def test_a_jump_of_the_hand_disengages_instead_of_moving_the_arm():
    pol = TeleopPolicy(TeleopConfig(max_hand_step_m=0.25))
    engage(pol)
    d = pol.on_hand(hand(4, (0.5, 0.0, 1.0)), 132 * MS, TCP)
    assert (d.action, d.reason) == ("hold", "hand_jump")


def test_other_side_is_ignored_and_commands_disengage():
    pol = TeleopPolicy()
    engage(pol)
    left = HandState(5, 99, "left", True, (1.0, 1.0, 1.0), (0, 0, 0, 1.0), "fist", 1.0, 1.0)
    assert pol.on_hand(left, 140 * MS, TCP).action == "none" and pol.engaged
    assert pol.on_command("stop").action == "hold" and not pol.engaged


def test_orientation_following_applies_the_hands_rotation_since_engage():
    pol = TeleopPolicy(TeleopConfig(follow_orientation=True))
    engage(pol)
    c, s = np.cos(np.pi / 8), np.sin(np.pi / 8)  # 45 deg about world z
    msg = HandState(200 * MS, 10, "right", True, (0, 0, 1.0), (0, 0, s, c), "palm", 0.9, 0.9)
    d = pol.on_hand(msg, 200 * MS, TCP)
    rz = pin.utils.rpyToMatrix(0, 0, np.pi / 4)
    np.testing.assert_allclose(d.target.rotation, rz @ TCP.rotation, atol=1e-12)


def test_a_relaxed_hanging_open_hand_does_not_engage():
    pol = TeleopPolicy(TeleopConfig(engage_min_z_m=1.0))
    engage(pol, 5, centre=(0.0, 0.3, 0.8))
    assert not pol.engaged
    engage(pol, 3, centre=(0.0, 0.3, 1.1), start=10)
    assert pol.engaged


def test_one_euro_filter_cuts_noise_on_a_still_hand_and_lags_little_on_a_moving_one():
    from robot.filters import OneEuro

    rng = np.random.default_rng(0)
    f = OneEuro(1.5, 8.0)
    still = [f(rng.normal(0, 0.01, 3), i * 33 * MS) for i in range(300)]
    assert np.std(np.array(still[30:])) < 0.5 * 0.01  # noise std 1 cm -> under half (4.4 mm)
    f.reset()
    v = 0.5  # [m/s]
    out = [f(np.array([v * i / 30, 0, 0]), i * 33_333_333) for i in range(90)]
    lag_m = v * 89 / 30 - out[-1][0]
    assert lag_m < 0.5 * v * 0.1  # under 50 ms of lag at 0.5 m/s


# -- dynamic gestures ------------------------------------------------------------------------
def gesture(seq, state, ray=None):
    from bridge.messages import GestureState

    o, d = (None, None) if ray is None else ray
    return GestureState(seq * 33 * MS, seq, "right", state, {state: 0.9}, o, d)


DOWN45 = ((1.5, 0.2, 0.5), (-np.sqrt(0.5), 0.0, -np.sqrt(0.5)))  # meets z = 0 at (1.0, 0.2, 0)


def seen(pol, seq, state, ray=None, posture="fist"):
    """One camera frame: the steering hand in view, and its arm's GestureState."""
    pol.on_hand(hand(seq, posture=posture), seq * 33 * MS, TCP)
    return pol.on_gesture(gesture(seq, state, ray), TCP).action


def in_view(pol, posture="fist"):
    """A HandState of the steering hand in view (a closed, pointing hand does not engage)."""
    pol.on_hand(hand(0, posture=posture, t_ms=0), 0, TCP)
    return pol


def test_pointing_moves_the_tcp_above_where_the_ray_meets_the_table_once_per_stroke():
    pol = in_view(TeleopPolicy(TeleopConfig(gesture_frames=4, point_frames=6,
                                            point_hover_m=0.15)))
    out = [pol.on_gesture(gesture(i, "pointing", DOWN45), TCP) for i in range(1, 10)]
    moves = [d for d in out if d.action == "move"]
    assert len(moves) == 1 and out[5].action == "move"  # on the 6th ray, not before
    np.testing.assert_allclose(moves[0].target.translation, [1.0, 0.2, 0.15], atol=1e-12)
    np.testing.assert_allclose(moves[0].target.rotation, TCP.rotation)  # the tool keeps its attitude
    # a held pointing arm read as idle for a moment does not start a new stroke
    pol.on_gesture(gesture(10, "idle"), TCP)
    assert all(pol.on_gesture(gesture(i, "pointing", DOWN45), TCP).action == "none"
               for i in range(11, 16))
    # a retraction for a moment does not end the stroke either; a retraction does
    pol.on_gesture(gesture(16, "retraction"), TCP)
    assert all(pol.on_gesture(gesture(i, "pointing", DOWN45), TCP).action == "none"
               for i in range(17, 22))
    for i in range(22, 26):
        pol.on_gesture(gesture(i, "retraction"), TCP)
    assert [pol.on_gesture(gesture(i, "pointing", DOWN45), TCP).action
            for i in range(26, 32)][-1] == "move"


def test_no_gesture_acts_while_the_hand_is_out_of_view():
    pol = in_view(TeleopPolicy(TeleopConfig(gesture_frames=2)))
    for i in range(1, 8):  # the hand out of view: its arm's "hello" is not acted on
        pol.on_hand(hand(i, detected=False), i * 33 * MS, TCP)
        assert pol.on_gesture(gesture(i, "hello"), TCP).action == "none"
    # back in view in the middle of that "hello": an arm coming back is not a wave
    assert [seen(pol, i, "hello") for i in range(8, 12)] == ["none"] * 4
    # a wave seen from its start is
    assert [seen(pol, i, s) for i, s in zip(range(12, 15), ("idle", "hello", "hello"))] == \
        ["none", "none", "home"]


def test_pointing_without_a_ray_or_at_the_sky_does_nothing():
    pol = in_view(TeleopPolicy(TeleopConfig(gesture_frames=2, point_frames=2)))
    up = ((1.5, 0.0, 0.5), (-np.sqrt(0.5), 0.0, np.sqrt(0.5)))
    assert all(pol.on_gesture(gesture(i, "pointing"), TCP).action == "none" for i in range(1, 6))
    assert all(pol.on_gesture(gesture(i, "pointing", up), TCP).action == "none" for i in range(6, 12))


def test_hello_goes_home_even_from_an_engaged_clutch_and_pointing_waits_for_a_fist():
    pol = TeleopPolicy(TeleopConfig(gesture_frames=3))
    engage(pol)
    assert all(pol.on_gesture(gesture(i, "pointing", DOWN45), TCP).action == "none"
               for i in range(4, 10))  # an engaged hand steers
    acts = [pol.on_gesture(gesture(i, "hello"), TCP).action for i in range(10, 16)]
    assert acts.count("home") == 1 and acts.index("home") == 2  # the 3rd hello in a row
    assert not pol.engaged and pol.reason == "hello"
    ack = TeleopPolicy(TeleopConfig(gesture_frames=3, hello_action="acknowledge"))
    acts = [seen(ack, i, "hello") for i in range(1, 6)]
    assert acts.count("acknowledge") == 1 and "home" not in acts
    with pytest.raises(ValueError, match="hello_action"):
        TeleopConfig(hello_action="dance")


def test_a_dwell_needs_the_palms_held_not_only_slow_frame_to_frame():
    cfg = TeleopConfig(engage_frames=6, engage_dwell_m=0.03, filter_min_cutoff_hz=0)
    pol = TeleopPolicy(cfg)
    # 3 cm per frame is "steady" frame to frame, but six of them span 15 cm: no hold
    for i in range(1, 7):
        pol.on_hand(hand(i, (0.03 * i, 0.0, 1.0)), i * 33 * MS, TCP)
    assert not pol.engaged
    for i in range(7, 13):  # then held within a few millimetres
        pol.on_hand(hand(i, (0.2 + 0.002 * (i % 2), 0.0, 1.0)), i * 33 * MS, TCP)
    assert pol.engaged


def test_a_palm_raised_to_wave_does_not_engage():
    pol = TeleopPolicy(TeleopConfig(gesture_frames=3))
    for i in range(1, 4):
        pol.on_gesture(gesture(i, "hello"), TCP)
    engage(pol, 6, start=4)
    assert not pol.engaged
    for i in range(10, 50):
        pol.on_gesture(gesture(i, "idle"), TCP)
    engage(pol, 3, start=50)
    assert pol.engaged


def test_a_gesture_state_that_stopped_coming_does_not_block_engaging():
    """If GestureStates stop (perception runs without gestures, or went), the last one
    ("preparation") must not keep the palm clutch from engaging."""
    pol = TeleopPolicy(TeleopConfig(stale_timeout_s=0.15))
    pol.on_gesture(gesture(1, "preparation"), TCP)  # at 33 ms
    engage(pol, 3, start=2)  # 66-132 ms: the gesture is fresh, no engage
    assert not pol.engaged
    engage(pol, 3, start=10)  # 330-396 ms: it is stale now
    assert pol.engaged
