"""The particle-filter arm tracker against the renderer's true arm angles."""

from __future__ import annotations

import numpy as np

from perception.gestures.arm_from_depth import body_frame
from perception.gestures.arm_tracker import ArmParticleFilter, arm_points
from perception.synthetic.human import arm_dh
from perception.training.arm_gesture_data import angle_errors_deg, depth_gesture_sequence


def test_batched_forward_kinematics_is_the_body_models():
    rng = np.random.default_rng(0)
    R = body_frame(np.array([-1.0, 0.3, 0.0]))
    q = rng.uniform([-0.5, -0.5, -1.5, 0.0], [2.5, 1.5, 1.5, 2.4], (50, 4))
    H = 1.8
    for side, sy in (("left", 1.0), ("right", -1.0)):
        elbow, wrist, _ = arm_points(q, np.zeros(3), R, H, side)
        for i in range(len(q)):
            e, w = arm_dh(q[i] * np.array([1.0, sy, sy, 1.0]), 0.186 * H, 0.146 * H)
            np.testing.assert_allclose(elbow[i], R @ e, atol=1e-12)
            np.testing.assert_allclose(wrist[i], R @ w, atol=1e-12)


def test_particle_filter_angles_beat_the_analytic_ones_on_rendered_gestures():
    seq = depth_gesture_sequence(3, n_gestures=3)
    pf, an = angle_errors_deg([seq], "q_pf"), angle_errors_deg([seq], "q_analytic")
    assert pf["coverage"] == 1.0  # it carries on where the tracker lost the hand
    for k in ("q1", "q2", "q4"):
        assert pf[k]["p50"] < 12.0, (k, pf)
    # the elbow: the analytic solution guesses it hangs low; the filter sees where it is
    assert pf["q2"]["p50"] + pf["q4"]["p50"] < an["q2"]["p50"] + an["q4"]["p50"], (pf, an)


def test_no_head_means_no_arm_and_a_fresh_start():
    f = ArmParticleFilter("right")
    assert f.update(None, None, None) is None and f.particles is None


def test_the_orientation_hmm_follows_a_turning_operator_and_the_arm_with_it():
    """The operator turns to and fro by 35 deg while gesturing: the HMM's heading stays
    near the renderer's, and the filter hung from it gets the flexion better than the one
    that takes the body as facing the camera."""
    seq = depth_gesture_sequence(4, n_gestures=2, turn_deg=35.0)
    err = seq.heading_err_deg[np.isfinite(seq.heading_err_deg)]
    assert len(err) > 0.95 * len(seq.labels)
    assert np.percentile(err, 90) < 12.0, np.percentile(err, [50, 90])
    n = len(seq.labels)
    turn = np.degrees(np.abs(np.radians(35.0) * np.sin(2 * np.pi * np.arange(n) / 180.0)))
    assert np.median(turn) > 15.0  # what the facing-camera assumption is off by
    hmm, facing = angle_errors_deg([seq], "q_pf_hmm"), angle_errors_deg([seq], "q_pf")
    assert hmm["q1"]["p50"] < facing["q1"]["p50"], (hmm, facing)


def test_the_filters_first_frames_are_no_pose_and_are_not_classified(five_state_model):
    """A filter (re)starts with particles spread over the joint ranges: its first
    estimates are far from the arm (a waving pose came out of them in a teleop run), so
    `ArmGestures` reports idle until `warmup_frames` have passed."""
    from perception.gestures.arm_gestures import ArmGestures
    from perception.hands import HandTracker
    from perception.synthetic.gesture_motion import REST
    from perception.synthetic.human import Anthropometry, ArmPose, BodyPose, Operator
    from perception.synthetic.scene import FLOOR_Z, Camera, SceneConfig, SceneRenderer
    from perception.synthetic.scripts import OPERATOR_X

    op = Operator(Anthropometry())
    cam = Camera.front("224x171", operator_x=OPERATOR_X)
    ren, tr = SceneRenderer(cam, SceneConfig()), HandTracker()
    pose = BodyPose(np.array([OPERATOR_X, 0.0, FLOOR_Z]), np.pi, 0.0, ArmPose(REST.copy()),
                    ArmPose(REST.copy()))
    g = ArmGestures(five_state_model)
    errs = []
    for k in range(g.config.warmup_frames + 3):
        rf = ren.render(op, pose, rng=np.random.default_rng(k))
        res = tr.update(rf.frame)
        out = g.update(rf.frame, res.head_world, {"right": res.hands["right"].p_world
                                                  if res.hands["right"].detected else None})
        errs.append(np.degrees(np.abs(out["right"].q - REST)).max())
        if k < g.config.warmup_frames:
            assert out["right"].state == "idle" and out["right"].raw_state == "idle"
    # the first estimates, from particles drawn anywhere, are far from the arm (here
    # 12, 24, 23, 25, 22 deg in the warm-up, 11 after it)
    assert max(errs[:g.config.warmup_frames]) > 20.0
    assert g.frames["right"] == g.config.warmup_frames + 3


def test_the_filter_learns_a_short_arm_and_keeps_a_pointing_arm_straight():
    """Operator 500's arms are 3 % shorter and shoulders 9 % narrower than the body model's:
    a straight arm pointing aside ends 3-4 cm nearer than the model's reach, which a
    filter with the model's lengths explains with a bent elbow. Each particle's own arm
    length removes that (truth: the renderer's elbow angle)."""
    from perception.gestures.arm_tracker import ArmTrackerConfig
    from perception.synthetic.gesture_motion import STATES

    def elbow_err(cfg):
        seq = depth_gesture_sequence(500, n_gestures=3, pf=cfg)
        pt = seq.labels == STATES.index("pointing")
        return np.degrees(np.median(np.abs(seq.q_pf[pt, 3] - seq.q_true[pt, 3])))

    fixed = elbow_err(ArmTrackerConfig(seed=500, arm_scale_range=(1.0, 1.0)))
    learnt = elbow_err(ArmTrackerConfig(seed=500))
    assert learnt < 5.0 and fixed > 2 * learnt, (learnt, fixed)
