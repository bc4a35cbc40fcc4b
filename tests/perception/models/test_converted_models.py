"""The shipped models, converted from scikit-learn / hmmlearn pickles to arrays + JSON,
give the outputs the pickled ones gave.

`shipped_model_outputs.npz` was written once, before the conversion, by loading each
pickled model with the libraries that trained it (scikit-learn 1.9.1, hmmlearn 0.3.3)
and evaluating it on fixed inputs: perturbed support vectors for the posture SVMs,
feature rows spanning the trees' thresholds, sine-wave arm angles for the five-state
MLPs, and symbol paths sampled from each gesture's HMM for the assembly classifier.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from perception.assembly import AssemblyClassifier
from perception.gestures import FiveStateClassifier
from perception.hands import CandidateModel, CentreModel
from perception.kernels import trees as tree_kernels
from perception.posture import PostureClassifier
from perception.training.defaults import SHIPPED_DIR, model_file

REF = np.load(Path(__file__).with_name("shipped_model_outputs.npz"))
TOL = dict(rtol=1e-9, atol=1e-9)


def _shipped(cls, name):
    return cls.load(SHIPPED_DIR / model_file(name))


def test_the_posture_svms_give_the_pickled_decision_values_and_confidences():
    p = _shipped(PostureClassifier, "posture")
    n_shape = len(p.scaler_.mean)
    for key, amp in (("posture", False), ("posture_amp", True)):
        X = REF[f"{key}_x"]
        np.testing.assert_allclose(p._margin(X, amp), REF[f"{key}_margin"], **TOL)
        conf = [p.predict_features(x[:n_shape], x[n_shape:] if amp else None)[1] for x in X]
        np.testing.assert_allclose(conf, REF[f"{key}_conf"], **TOL)


@pytest.mark.parametrize("name,cls", [("centre", CentreModel), ("candidates", CandidateModel)])
def test_the_boosted_trees_give_the_pickled_predictions(name, cls):
    m = _shipped(cls, name)
    got = np.array([tree_kernels.predict(m._packed, x) for x in REF[f"{name}_x"]])
    np.testing.assert_allclose(got, REF[f"{name}_y"], **TOL)
    if name == "candidates":
        np.testing.assert_allclose([m.score(x) for x in REF["candidates_x"]], REF["candidates_score"], **TOL)


def test_the_five_state_mlps_give_the_pickled_scores_frame_by_frame():
    clf = _shipped(FiveStateClassifier, "five-state")
    for q, want in zip(REF["five_q"], REF["five_scores"]):
        clf.reset()
        got = [list(clf.update(a)[1].values()) for a in q]
        np.testing.assert_allclose(got, want, **TOL)


def test_the_assembly_hmms_give_the_pickled_symbols_scores_labels_and_screw_odds():
    clf = _shipped(AssemblyClassifier, "assembly")
    names = list(REF["asm_names"])
    assert list(clf.hmms) == names
    windows = np.split(REF["asm_x"], np.cumsum(REF["asm_lens"])[:-1])
    np.testing.assert_array_equal(np.concatenate([clf.km.predict(w) for w in windows]), REF["asm_symbols"])
    for w, scores, label, p in zip(windows, REF["asm_scores"], REF["asm_labels"], REF["asm_p_screw"]):
        got, s = clf.classify(w)
        assert got == label
        np.testing.assert_allclose([s[g] for g in names], scores, **TOL)
        np.testing.assert_allclose(clf.join_screw.p_screw(w), p, **TOL)
