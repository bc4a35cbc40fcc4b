"""Arm angles, the five-state classifier, and real Kinect skeletons across persons."""

from __future__ import annotations

import numpy as np
import pytest

from perception.arm_angles import arm_angles, arm_angles_batch, torso_frame, torso_frames
from perception.five_state import ClassLabelFilter, FiveStateClassifier, FiveStateConfig
from perception.gesture_motion import STATES, operator_sequences
from perception.human import Anthropometry, ArmPose, BodyPose, Operator
from tests.conftest import SHARED_DATA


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


@pytest.fixture(scope="module")
def classifiers():
    a = [s for o in range(6) for s in operator_sequences(o)]
    b = [s for o in range(6, 10) for s in operator_sequences(o)]
    return {fb: FiveStateClassifier(FiveStateConfig(feedback=fb)).fit(a, b if fb else None)
            for fb in (True, False)}


def test_five_states_are_told_apart_on_operators_never_seen(classifiers):
    test = [s for o in range(200, 204) for s in operator_sequences(o)]
    y = np.concatenate([lab for _, lab in test])
    for clf in classifiers.values():
        p = np.concatenate([clf.predict_sequence(q) for q, _ in test])
        for state in ("idle", "pointing", "hello"):
            i = STATES.index(state)
            assert np.mean(p[y == i] == i) > 0.85, state
            assert np.mean(p[y != i] == i) < 0.12, state
        for state in ("preparation", "retraction"):  # the short transitions
            i = STATES.index(state)
            assert np.mean(p[y == i] == i) > 0.5, state


def test_the_late_oracle_loses_its_lag_at_the_start_of_every_phase():
    """A state reported k frames late misses the first k frames of each phase: TP = (L - k) / L."""
    from perception.eval_gestures import late_oracle_tp

    lab = np.repeat([0, 1, 2, 3, 4, 0], [10, 5, 10, 10, 5, 10])
    tp = late_oracle_tp([(None, lab)], lags=(2,))["2"]
    assert tp == {"idle": 0.9, "preparation": 0.6, "pointing": 0.8, "hello": 0.8, "retraction": 0.6}


def test_lagged_labels_are_the_state_of_the_frame_lag_frames_back():
    from perception.five_state import lagged

    lab = np.array([0, 0, 1, 1, 1, 2])
    assert list(lagged(lab, 2)) == [0, 0, 0, 0, 1, 1]
    assert list(lagged(lab, 0)) == list(lab) and list(lagged(lab[:1], 3)) == [0]


def test_looking_ahead_sees_the_short_transitions_a_causal_window_misses(classifiers):
    """A min-jerk move barely moves in its first and last frames: a window that ends at the
    frame misses them, one holding 5 frames after it sees them."""
    from perception.five_state import lagged

    a = [s for o in range(6) for s in operator_sequences(o)]
    late = FiveStateClassifier(FiveStateConfig(feedback=False, lag=5)).fit(a)
    test = [s for o in range(200, 204) for s in operator_sequences(o)]
    y = np.concatenate([lab for _, lab in test])
    y5 = np.concatenate([lagged(lab, 5) for _, lab in test])
    p0 = np.concatenate([classifiers[False].predict_sequence(q) for q, _ in test])
    p5 = np.concatenate([late.predict_sequence(q) for q, _ in test])
    for state in ("preparation", "retraction"):
        i = STATES.index(state)
        assert np.mean(p5[y5 == i] == i) > np.mean(p0[y == i] == i) + 0.03, state


def test_the_fed_back_mlp_learns_from_posteriors_as_unsure_as_unseen_operators_get(classifiers):
    """The final MLP's training feedback comes from MLPs that did not see the sequence: as
    right about it as about operators never seen, not as about their own training data."""
    from perception.five_state import windows

    clf = classifiers[True]
    a = [s for o in range(6) for s in operator_sequences(o)]
    test = [s for o in range(200, 204) for s in operator_sequences(o)]
    Xs = [clf.scaler.transform(windows(q)) for q, _ in a]

    def acc(posts, seqs):
        return np.mean(np.concatenate([np.argmax(p, 1) == lab for p, (_, lab) in zip(posts, seqs)]))

    held_out = acc(clf._held_out_posteriors(Xs, [lab for _, lab in a]), a)
    in_sample = acc([clf._proba(clf.mlp0, x) for x in Xs], a)
    unseen = acc([clf._proba(clf.mlp0, clf.scaler.transform(windows(q))) for q, _ in test], test)
    assert abs(held_out - unseen) < abs(in_sample - unseen)
    assert in_sample > held_out


def test_online_update_matches_the_batch_run_and_the_filter_debounces(classifiers):
    clf = classifiers[True]
    q, _ = operator_sequences(300)[0]
    batch = clf.predict_sequence(q[:200])
    clf.reset()
    online = [STATES.index(clf.update(a)[0]) for a in q[:200]]
    assert list(batch) == online
    f = ClassLabelFilter(5, 3)
    out = [f(x) for x in ["idle", "hello", "idle", "idle", "hello", "hello", "hello"]]
    assert out[:2] == [None, None] and out[3] == "idle" and out[-1] == "hello"


MSRC = SHARED_DATA / "msrc12"
UTK = SHARED_DATA / "utkinect"


@pytest.mark.skipif(not MSRC.is_dir(), reason="shared MSRC-12 recordings not present")
def test_msrc12_gestures_are_recognised_for_persons_never_seen():
    from perception.segment_classifier import cross_person
    from perception.skeleton import read_msrc12

    segs = read_msrc12(MSRC)
    assert {s.label for s in segs} == {"lift_arms", "push_right", "shoot", "had_enough"}
    assert len({s.person for s in segs}) == 12 and len(segs) > 400
    r = cross_person(segs, {"09", "10", "11", "12"})
    assert r["accuracy"] >= 0.9


@pytest.mark.skipif(not UTK.is_dir(), reason="shared UTKinect recordings not present")
def test_utkinect_arm_actions_across_persons():
    from perception.segment_classifier import cross_person
    from perception.skeleton import read_utkinect

    segs = [s for s in read_utkinect(UTK) if s.label in ("waveHands", "push", "pull", "clapHands")]
    r = cross_person(segs, {"s08", "s09", "s10"})
    assert r["accuracy"] >= 0.8


def test_assembly_gestures_by_kmeans_and_hmms_on_operators_never_seen():
    from perception.assembly_hmm import AssemblyClassifier, confusion
    from perception.assembly_motion import GESTURES, operator_performances

    train = [p for o in range(5) for p in operator_performances(o, repeats=3)]
    test = [p for o in range(400, 403) for p in operator_performances(o, repeats=2)]
    clf = AssemblyClassifier().fit(train)
    r = confusion(clf, test)
    assert r["accuracy"] >= 0.9
    assert set(r["recall"]) == set(GESTURES)
    # random route features are rejected, not forced into a gesture
    rng = np.random.default_rng(0)
    label, _ = clf.classify(rng.normal(0, 0.3, (40, 36)))
    assert label == "none"


def test_body_features_measure_displacement_lean_and_knees():
    from perception.skeleton import J, body_features

    f = np.zeros((20, 3))  # Kinect frame: y up; the person faces -z (toward the camera)
    pts = {"hip_center": (0, 1.0, 0), "shoulder_center": (0, 1.5, 0), "head": (0, 1.7, 0),
           "shoulder_left": (0.2, 1.45, 0), "shoulder_right": (-0.2, 1.45, 0),
           "hip_left": (0.1, 1.0, 0), "hip_right": (-0.1, 1.0, 0),
           "knee_left": (0.1, 0.55, 0), "knee_right": (-0.1, 0.55, 0),
           "ankle_left": (0.1, 0.1, 0), "ankle_right": (-0.1, 0.1, 0)}
    for name, p in pts.items():
        f[J[name]] = p
    seq = np.repeat(f[None], 3, 0)
    seq[2] += np.array([0.4, 0.0, 0.0])  # a step of one shoulder width sideways
    b = body_features(seq)
    # toward shoulder_left: one width along the torso's left axis (x forward, y left, z up)
    np.testing.assert_allclose(b[2, :3], [0.0, 1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(b[:, 3], 0.0, atol=1e-9)  # upright
    np.testing.assert_allclose(b[:, 4], 0.7 / 0.4)  # head 0.7 m above the hips
    np.testing.assert_allclose(b[:, 5:], np.pi)  # straight knees


@pytest.mark.skipif(not UTK.is_dir(), reason="shared UTKinect recordings not present")
def test_utkinect_whole_body_actions_pick_body_features_and_are_recognised():
    from perception.segment_classifier import cross_person
    from perception.skeleton import read_utkinect

    segs = read_utkinect(UTK)
    assert len({s.label for s in segs}) == 10
    r = cross_person(segs, {"s08", "s09", "s10"})
    assert r["features"]["features"] == "arm+body" and r["accuracy"] >= 0.85, r


def test_travel_ratio_sees_a_to_and_fro_that_the_excursion_does_not():
    """Out to 0.2 m and back: the path is twice the excursion (ratio 1); a to-and-fro of
    +-5 cm, 4 times, at the far end adds 0.8 m of path and nothing to the excursion."""
    from perception.join_screw import RIGHT, join_screw_features

    n = 60
    out_back = np.zeros((n, 36))
    s = np.r_[np.linspace(0, 1, n // 2), np.linspace(1, 0, n // 2)]
    out_back[:, RIGHT[0]] = 0.2 * s
    lo, _, _ = join_screw_features(out_back)
    assert np.exp(lo) == pytest.approx(1.0, abs=0.05)
    screw = np.zeros((3 * n, 36))
    screw[:n // 2, RIGHT[0]] = 0.2 * np.linspace(0, 1, n // 2)
    t = np.linspace(0, 4, 2 * n)
    screw[n // 2:n // 2 + 2 * n, RIGHT[0]] = 0.2
    screw[n // 2:n // 2 + 2 * n, RIGHT[1]] = 0.05 * np.sin(2 * np.pi * t)
    screw[n // 2 + 2 * n:, RIGHT[0]] = 0.2 * np.linspace(1, 0, n // 2)
    ls, _, _ = join_screw_features(screw)
    path = 0.4 + 4 * 4 * 0.05  # out and back, plus 4 periods of 4 x 5 cm
    assert np.exp(ls) == pytest.approx(path / 0.4, rel=0.15)


def test_join_and_screw_are_told_apart_on_operators_never_seen():
    from perception.assembly_motion import operator_performances
    from perception.join_screw import JoinScrew

    train = [p for o in range(5) for p in operator_performances(o, repeats=3)]
    test = [(g, f) for o in range(400, 404) for g, f in operator_performances(o, repeats=3)
            if g in ("G3", "G4")]
    js = JoinScrew().fit(train)
    right = sum((js.p_screw(f) >= 0.5) == (g == "G4") for g, f in test)
    assert right / len(test) >= 0.95
    with pytest.raises(ValueError, match="G3 and G4"):
        JoinScrew().fit([p for p in train if p[0] != "G4"])


def test_a_half_made_move_is_no_gesture_even_where_the_task_expects_one(assembly_model):
    """The operator, about to join (G3, step 2), makes half a move toward the box, seen by
    the rendered top view; the recogniser must not take it for the join the task expects
    (nor for any step) and must take the real join after it. Truth: the script; the
    operators are not among the model's training operators."""
    from perception.assembly_depth import OperatorStyle, TopView, TopViewFeatures, rest_angles
    from perception.assembly_motion import gesture_angles
    from perception.assembly_online import AssemblyRecognizer
    from perception.human import Operator

    view = TopView()
    for o in (200, 201):
        style = OperatorStyle.random(o, view.operator_x)
        op, feats = Operator(style.body), TopViewFeatures(view, seed=o)
        rng = np.random.default_rng(o)
        rec, events = AssemblyRecognizer(assembly_model), []
        for g, amp in (("G1", style.amp), ("G2", style.amp), ("G5", 0.5), ("G3", style.amp),
                       (None, 0.0)):
            left, right = rest_angles(int(view.fps * rng.uniform(0.5, 1.0)), rng)
            if g is not None:
                ql, qr = gesture_angles(g, rng, style.speed, amp, fps=view.fps)
                left, right = np.vstack([left, ql]), np.vstack([right, qr])
            for a, b in zip(left, right):
                e = rec.update(feats.frame(op, style.pose(a, b))[0])
                if e.event:
                    events.append((e.event, e.gesture, e.step_index))
        assert [e for e in events if e[0] != "rejected"] == [
            ("step_done", "G1", 1), ("step_done", "G2", 2), ("step_done", "G3", 3)], (o, events)
        assert ("rejected", "none", 2) in events, (o, events)  # seen as a motion, no gesture


class _ScriptedScorer:
    """Stands in for the HMMs: each whole motion gets the next (label, confidence)."""

    rest_ends = np.zeros(6)
    mean_frames: dict = {}
    reject_per_frame = -np.inf

    def __init__(self, script):
        self.script = list(script)


def _track(script, takes=None):
    """Feed one motion per scripted (label, confidence) through AssemblyRecognizer's
    segmentation (hands 0.3 m off rest for 10 frames); returns the events. `takes`: per
    motion, the trays whose part the hand takes half-way through it (the robot has put a
    part on every tray before each motion); None: the recogniser is told nothing of trays."""
    from perception.assembly_online import _ENDS, AssemblyRecognizer

    clf = _ScriptedScorer(script)
    rec = AssemblyRecognizer(clf)
    rec._scores = lambda frames, final=False: (  # noqa: E731 - the classifier's verdicts
        clf.script.pop(0) + ({},) if final else ("none", 1.0, {}))
    events = []
    for i in range(len(script)):
        trays = {"right": True, "left": True}
        for k in range(30):
            if takes is not None:
                if k == 10:
                    trays.update(dict.fromkeys(takes[i], False))
                rec.set_trays(trays)
            f = np.zeros(36)
            f[_ENDS] = 0.3 if 5 <= k < 15 else 0.0
            e = rec.update(f)
            if e.event:
                events.append((e.event, e.gesture, e.step_index))
    return events


def test_after_a_missed_motion_the_next_steps_gesture_keeps_the_tracker_in_place():
    """The join (G3, step 2) is seen so badly it is rejected; the screw that follows is
    recognised at only 0.7. Without the miss that screw would be too unsure to leave the
    task's order (a skip needs 0.9); after it, it means the join was made: the tracker
    moves on to the step after the screw instead of waiting for a join already done."""
    ev = _track([("G1", 1.0), ("G2", 1.0), ("none", 0.9), ("G4", 0.7), ("G1", 1.0)])
    assert ev == [("step_done", "G1", 1), ("step_done", "G2", 2), ("rejected", "none", 2),
                  ("skipped", "G4", 4), ("step_done", "G1", 5)]
    # with no miss before it, the same unsure screw leaves the step where it is
    ev = _track([("G1", 1.0), ("G2", 1.0), ("G4", 0.7), ("G3", 1.0)])
    assert ev == [("step_done", "G1", 1), ("step_done", "G2", 2), ("uncertain", "G4", 2),
                  ("step_done", "G3", 3)]


def test_a_take_gesture_that_takes_no_part_is_no_take():
    """The operator reaches toward the right tray like a take (G1) but comes back empty
    (its part stays on the tray, the tray sensor says so), then takes it. Told the trays,
    the recogniser does not call the reach the take: the step stays, and the real take
    completes it; without the trays the reach completes the step and the take reads as a
    repeat. A take whose part went completes its step as before, also through a skip."""
    script = [("G1", 1.0), ("G1", 1.0), ("G2", 1.0)]
    ev = _track(script, takes=[(), ("right",), ("left",)])
    assert ev == [("no_take", "G1", 0), ("step_done", "G1", 1), ("step_done", "G2", 2)]
    assert _track(script) == [("step_done", "G1", 1), ("repeated", "G1", 1),
                              ("step_done", "G2", 2)]
    # the take of the left part seen, that of the right missed (rejected): both are done
    ev = _track([("none", 0.9), ("G2", 1.0), ("G3", 1.0)],
                takes=[("right",), ("left",), ()])
    assert ev == [("rejected", "none", 0), ("skipped", "G2", 2), ("step_done", "G3", 3)]
    from perception.assembly_online import AssemblyRecognizer
    with pytest.raises(ValueError, match="trays"):
        AssemblyRecognizer(_ScriptedScorer([])).set_trays({"middle": True})


def test_the_top_view_node_forgets_the_trays_of_a_robot_gone_silent():
    """RobotState.tray_parts reach the recogniser; when no RobotState has come for over a
    second of frames, the trays are unknown again (takes are then not checked), so a robot
    that stopped publishing cannot make every take read as empty-handed."""
    from bridge.messages import RobotState
    from perception.assembly_node import AssemblyPerception
    from perception.frame import DepthFrame, Intrinsics

    node = AssemblyPerception(_ScriptedScorer([]), heading=0.0)
    k = Intrinsics.from_fov(64, 48, 60.0, 45.0)

    def frame(t_s):
        return DepthFrame(np.zeros((48, 64), np.float32), k, stamp_ns=int(t_s * 1e9))

    node.on_robot(RobotState(0, 1, (0.0,) * 7, (0.0,) * 7, (0.6, 0.0, 0.3), (0, 0, 0, 1.0),
                             0.03, "servo", "idle", tray_parts=(1, 0)))
    node.process(frame(0.5))
    assert node.recognizer._trays == {"right": True, "left": False}
    out = node.process(frame(1.5))  # 1.5 s after the last RobotState
    assert node.recognizer._trays is None and out.step.event == ""


def test_a_boundary_tolerance_forgives_a_shift_within_it_and_only_that():
    """Labels one frame late are all right with a 1-frame tolerance; two frames late, the
    second frame of each phase is still wrong (TP = (L - 1) / L); a wrong label far from
    any change is wrong whatever the tolerance."""
    from perception.eval_gestures import tolerant_rates
    from perception.five_state import lagged

    lab = np.repeat([0, 1, 2, 3, 4, 0], [10, 5, 10, 10, 5, 10])
    one = tolerant_rates([lab], lagged(lab, 1), 1)
    assert all(r["tp"] == 1.0 and r["fp"] == 0.0 for r in one.values())
    two = tolerant_rates([lab], lagged(lab, 2), 1)
    assert two["preparation"]["tp"] == 0.8 and two["pointing"]["tp"] == 0.9
    far = lab.copy()
    far[2] = 3  # idle labelled hello, 8 frames from the first change
    assert tolerant_rates([lab], far, 2)["idle"]["tp"] == 0.95


def test_a_longer_window_reads_every_step_th_frame_ending_with_the_newest():
    from perception.five_state import windows

    q = np.arange(8, dtype=float)[:, None] * np.array([1.0, 10.0, 100.0, 1000.0])
    w = windows(q, history=6, step=2)  # frames t-4, t-2, t: the newest, then the others minus it
    np.testing.assert_array_equal(w[7], np.r_[q[7], q[3] - q[7], q[5] - q[7]])
    np.testing.assert_array_equal(w[0], np.r_[q[0], np.zeros(8)])  # the first frame repeated
    assert windows(q).shape == (8, 40)  # the seed's 10 frames x 4 angles


def test_an_ensemble_runs_online_as_the_averaged_sklearn_posteriors():
    """Online, frame by frame, a strided window and an ensemble give the labels of sklearn's
    averaged predict_proba on the batch windows."""
    from perception.five_state import windows

    a = [s for o in range(3) for s in operator_sequences(o)]
    cfg = FiveStateConfig(hidden=(16, 8), feedback=False, lag=2, history=12, step=3, ensemble=3,
                          jobs=2)
    clf = FiveStateClassifier(cfg).fit(a)
    q = operator_sequences(300)[0][0]
    X = clf.scaler.transform(windows(q, 12, 3))
    members = clf.mlp.mlps
    assert [m.random_state for m in members] == [0, 1, 2]
    mean = sum(m.predict_proba(X) for m in members) / len(members)
    np.testing.assert_array_equal(clf.predict_sequence(q), members[0].classes_[mean.argmax(1)])


def test_a_sequence_time_warped_is_the_same_motion_at_another_speed():
    """A ramp played twice as fast keeps every second frame; half as fast, the midpoints
    between frames appear; each new frame takes the label of the nearest old one."""
    from perception.five_state import time_warped

    q = np.arange(9, dtype=float)[:, None] * np.array([1.0, -2.0, 0.5, 3.0])
    lab = np.array([0, 0, 1, 1, 1, 2, 2, 2, 0])
    fast, lf = time_warped(q, lab, 2.0)
    np.testing.assert_allclose(fast, q[::2])
    assert list(lf) == list(lab[::2])
    slow, ls = time_warped(q, lab, 0.5)
    assert len(slow) == 17
    np.testing.assert_allclose(slow[1::2], (q[:-1] + q[1:]) / 2)
    assert list(ls[::2]) == list(lab)


def test_the_balanced_rule_divides_the_posterior_by_each_state_share_of_training():
    """With `balanced`, the state said is the argmax of sklearn's posterior divided by each
    state's share of the training frames, and the scores are that, summing to one."""
    from perception.five_state import windows

    a = [s for o in range(3) for s in operator_sequences(o)]
    clf = FiveStateClassifier(FiveStateConfig(hidden=(16, 8), feedback=False, balanced=True)).fit(a)
    share = np.bincount(np.concatenate([lab for _, lab in a]), minlength=len(STATES))
    share = share / share.sum()
    q = operator_sequences(300)[0][0]
    P = np.zeros((len(q), len(STATES)))
    P[:, clf.mlp.classes_] = clf.mlp.predict_proba(clf.scaler.transform(windows(q)))
    want = (P / share).argmax(1)
    assert np.any(want != P.argmax(1))  # the rule changes some frames' state
    np.testing.assert_array_equal(clf.predict_sequence(q), want)
    clf.reset()
    state, scores = clf.update(q[0])
    w = P[0] / share
    assert state == STATES[int(w.argmax())]
    np.testing.assert_allclose([scores[s] for s in STATES], w / w.sum(), rtol=1e-9)
