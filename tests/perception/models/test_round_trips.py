"""A freshly fitted model of every kind, saved and loaded, gives the same outputs."""

from __future__ import annotations

import numpy as np

from perception.assembly import AssemblyClassifier
from perception.gestures import FiveStateClassifier, FiveStateConfig
from perception.synthetic.assembly_motion import operator_performances
from perception.synthetic.gesture_motion import operator_sequences


def test_an_assembly_classifier_comes_back_with_its_hmms_thresholds_and_join_screw(tmp_path):
    perf = [p for o in range(3) for p in operator_performances(o, repeats=2)]
    clf = AssemblyClassifier(k=8, states=3).fit(perf)
    back = AssemblyClassifier.load(clf.save(tmp_path / "a"))
    assert back.get_params() == clf.get_params() and list(back.hmms) == list(clf.hmms)
    assert back.reject_per_frame == clf.reject_per_frame and back.mean_frames == clf.mean_frames
    for _, f in operator_performances(9, repeats=1):
        (g1, s1), (g2, s2) = clf.classify(f), back.classify(f)
        assert g1 == g2 and s1 == s2


def test_a_five_state_classifier_with_rbf_feedback_and_an_ensemble_comes_back_the_same(tmp_path):
    a = [s for o in range(3) for s in operator_sequences(o)]
    b = [s for o in range(3, 5) for s in operator_sequences(o)]
    for cfg in (FiveStateConfig(hidden=(16, 8), feedback=True, rbf_centres=6),
                FiveStateConfig(hidden=(16, 8), feedback=False, ensemble=2, history=12, step=3, lag=2)):
        clf = FiveStateClassifier(cfg).fit(a, b if cfg.feedback else None)
        back = FiveStateClassifier.load(clf.save(tmp_path / "f"))
        assert back.config == clf.config
        q = operator_sequences(77)[0][0]
        np.testing.assert_array_equal(back.predict_sequence(q), clf.predict_sequence(q))
