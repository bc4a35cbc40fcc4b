"""The five-state classifier (MLP + RBF feedback) on operators never seen."""

from __future__ import annotations

import numpy as np
import pytest

from perception.gestures.five_state import ClassLabelFilter, FiveStateClassifier, FiveStateConfig
from perception.synthetic.gesture_motion import STATES, operator_sequences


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
    from perception.eval.gestures import late_oracle_tp

    lab = np.repeat([0, 1, 2, 3, 4, 0], [10, 5, 10, 10, 5, 10])
    tp = late_oracle_tp([(None, lab)], lags=(2,))["2"]
    assert tp == {"idle": 0.9, "preparation": 0.6, "pointing": 0.8, "hello": 0.8, "retraction": 0.6}


def test_lagged_labels_are_the_state_of_the_frame_lag_frames_back():
    from perception.gestures.five_state import lagged

    lab = np.array([0, 0, 1, 1, 1, 2])
    assert list(lagged(lab, 2)) == [0, 0, 0, 0, 1, 1]
    assert list(lagged(lab, 0)) == list(lab) and list(lagged(lab[:1], 3)) == [0]


def test_looking_ahead_sees_the_short_transitions_a_causal_window_misses(classifiers):
    """A min-jerk move barely moves in its first and last frames: a window that ends at the
    frame misses them, one holding 5 frames after it sees them."""
    from perception.gestures.five_state import lagged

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
    from perception.gestures.five_state import windows

    clf = classifiers[True]
    a = [s for o in range(6) for s in operator_sequences(o)]
    test = [s for o in range(200, 204) for s in operator_sequences(o)]
    Xs = [clf.scaler(windows(q)) for q, _ in a]

    def acc(posts, seqs):
        return np.mean(np.concatenate([np.argmax(p, 1) == lab for p, (_, lab) in zip(posts, seqs)]))

    held_out = acc(clf._held_out_posteriors(Xs, [lab for _, lab in a]), a)
    in_sample = acc([clf._proba([clf.mlp0], x) for x in Xs], a)
    unseen = acc([clf._proba([clf.mlp0], clf.scaler(windows(q))) for q, _ in test], test)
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


def test_a_boundary_tolerance_forgives_a_shift_within_it_and_only_that():
    """Labels one frame late are all right with a 1-frame tolerance; two frames late, the
    second frame of each phase is still wrong (TP = (L - 1) / L); a wrong label far from
    any change is wrong whatever the tolerance."""
    from perception.eval.gestures import tolerant_rates
    from perception.gestures.five_state import lagged

    lab = np.repeat([0, 1, 2, 3, 4, 0], [10, 5, 10, 10, 5, 10])
    one = tolerant_rates([lab], lagged(lab, 1), 1)
    assert all(r["tp"] == 1.0 and r["fp"] == 0.0 for r in one.values())
    two = tolerant_rates([lab], lagged(lab, 2), 1)
    assert two["preparation"]["tp"] == 0.8 and two["pointing"]["tp"] == 0.9
    far = lab.copy()
    far[2] = 3  # idle labelled hello, 8 frames from the first change
    assert tolerant_rates([lab], far, 2)["idle"]["tp"] == 0.95


def test_a_longer_window_reads_every_step_th_frame_ending_with_the_newest():
    from perception.gestures.five_state import windows

    q = np.arange(8, dtype=float)[:, None] * np.array([1.0, 10.0, 100.0, 1000.0])
    w = windows(q, history=6, step=2)  # frames t-4, t-2, t: the newest, then the others minus it
    np.testing.assert_array_equal(w[7], np.r_[q[7], q[3] - q[7], q[5] - q[7]])
    np.testing.assert_array_equal(w[0], np.r_[q[0], np.zeros(8)])  # the first frame repeated
    assert windows(q).shape == (8, 40)  # the seed's 10 frames x 4 angles


def test_an_ensemble_runs_online_as_the_averaged_sklearn_posteriors():
    """Online, frame by frame, a strided window and an ensemble give the labels of sklearn's
    averaged predict_proba on the batch windows."""
    from perception.gestures.five_state import windows

    a = [s for o in range(3) for s in operator_sequences(o)]
    cfg = FiveStateConfig(hidden=(16, 8), feedback=False, lag=2, history=12, step=3, ensemble=3,
                          jobs=2)
    clf = FiveStateClassifier(cfg).fit(a)
    q = operator_sequences(300)[0][0]
    X = clf._sklearn["scaler"].transform(windows(q, 12, 3))
    members = clf._sklearn["mlps"]
    assert [m.random_state for m in members] == [0, 1, 2]
    mean = sum(m.predict_proba(X) for m in members) / len(members)
    np.testing.assert_array_equal(clf.predict_sequence(q), members[0].classes_[mean.argmax(1)])


def test_a_sequence_time_warped_is_the_same_motion_at_another_speed():
    """A ramp played twice as fast keeps every second frame; half as fast, the midpoints
    between frames appear; each new frame takes the label of the nearest old one."""
    from perception.gestures.five_state import time_warped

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
    from perception.gestures.five_state import windows

    a = [s for o in range(3) for s in operator_sequences(o)]
    clf = FiveStateClassifier(FiveStateConfig(hidden=(16, 8), feedback=False, balanced=True)).fit(a)
    share = np.bincount(np.concatenate([lab for _, lab in a]), minlength=len(STATES))
    share = share / share.sum()
    q = operator_sequences(300)[0][0]
    P = np.zeros((len(q), len(STATES)))
    (mlp,) = clf._sklearn["mlps"]
    P[:, mlp.classes_] = mlp.predict_proba(clf._sklearn["scaler"].transform(windows(q)))
    want = (P / share).argmax(1)
    assert np.any(want != P.argmax(1))  # the rule changes some frames' state
    np.testing.assert_array_equal(clf.predict_sequence(q), want)
    clf.reset()
    state, scores = clf.update(q[0])
    w = P[0] / share
    assert state == STATES[int(w.argmax())]
    np.testing.assert_allclose([scores[s] for s in STATES], w / w.sum(), rtol=1e-9)
