"""The learnt choice among the tracker's hand candidates: against the renderer's true hands
on operators never seen (beside the fixed rules on the same frames), its compiled trees
against scikit-learn's own scores, persistence and refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest

from perception.errors import PerceptionError
from perception.hands import HandTracker
from perception.hands.candidates import N_FEATURES, CandidateModel
from perception.synthetic.noise import TofNoise
from perception.synthetic.poses import sample_front, torso_distance
from perception.synthetic.scene import SceneConfig, SceneRenderer
from perception.training.crops import operator, tracked_crops
from perception.training.defaults import default_candidate_model, train_ranker


@pytest.fixture(scope="module")
def rows():
    out: list = []
    for mm in (0.005, 0.010):
        list(tracked_crops(list(range(12)), 6, "224x171", TofNoise(sigma_1m=mm), seed=41,
                           candidates=out))
    return out


@pytest.fixture(scope="module")
def model(rows):
    return train_ranker(rows)


def test_the_compiled_trees_score_as_scikit_learn_does(rows, model):
    X = np.array([x for x, _ in rows[:300]])
    assert X.shape[1] == N_FEATURES
    ours = np.array([model.score(x) for x in X])
    np.testing.assert_allclose(ours, model._classifier.decision_function(X), rtol=1e-9, atol=1e-9)


def _found(frames, ranker):
    """(true hands within 10 cm of a reported one, reported hands 10 cm from both true ones)
    over the frames, the tracker choosing by `ranker` (None: its rules)."""
    found = false = 0
    for rf, op, pose in frames:
        res = HandTracker(ranker=ranker).update(rf.frame)
        got = [h.p_world for h in res.hands.values() if h.detected]
        for side, gt in rf.hands.items():
            if rf.in_view(side) and torso_distance(op, pose, gt.centre) >= 0.08:
                found += any(np.linalg.norm(p - gt.centre) < 0.10 for p in got)
        false += sum(min(np.linalg.norm(p - gt.centre) for gt in rf.hands.values()) > 0.10
                     for p in got)
    return found, false


def test_on_operators_never_seen_the_ranking_finds_more_hands_than_the_rules():
    """The shipped ranking (trained on operators 0-47) on random front views of held-out
    operators at 320x240 with 10 mm noise, where the rules lose most (elbows, thighs'
    stubs and forearms farther along the body than a hand), the renderer's true hands as
    the judge: the same tracker, the same frames (374 and 378 found, 53 and 20 false:
    a candidate the ranking scores under `min_hand_log_odds` is no hand)."""
    model = default_candidate_model()
    rng = np.random.default_rng(43)
    frames = []
    for i in range(300):
        op = operator(1000 + i % 30)
        s = sample_front(rng, "320x240", op)
        rf = SceneRenderer(s.camera, SceneConfig(noise=TofNoise(sigma_1m=0.010))).render(
            op, s.pose, rng=rng)
        frames.append((rf, op, s.pose))
    found_rules, false_rules = _found(frames, None)
    found_ranked, false_ranked = _found(frames, model)
    assert found_ranked >= found_rules + 2, (found_ranked, found_rules)
    assert false_ranked < 0.5 * false_rules, (false_ranked, false_rules)


def test_a_saved_model_scores_the_same_and_others_are_refused(rows, model, tmp_path):
    path = model.save(tmp_path / "ranker")
    back = CandidateModel.load(path)
    x = rows[0][0]
    assert back.score(x) == model.score(x)
    with pytest.raises(PerceptionError, match="wants 20 features"):
        back.score(x[:5])
    js = path.with_suffix(".json")
    header = json.loads(js.read_text())
    js.write_text(json.dumps(header | {"format": 99}))
    with pytest.raises(PerceptionError, match="format 99"):
        CandidateModel.load(path)
    js.write_text(json.dumps(header | {"kind": "centre"}))
    with pytest.raises(PerceptionError, match="not a candidates model"):
        CandidateModel.load(path)
    with pytest.raises(PerceptionError, match="not trained"):
        CandidateModel().score(x)


def test_training_refuses_rows_of_one_kind_or_the_wrong_width():
    X = np.zeros((40, N_FEATURES))
    with pytest.raises(PerceptionError, match="5 of each kind"):
        CandidateModel().fit(X, np.ones(40, bool))
    with pytest.raises(PerceptionError, match=r"\(n, 20\)"):
        CandidateModel().fit(np.zeros((40, 3)), np.arange(40) % 2 == 0)


def _cand(x: float, **kw):
    from perception.hands import Hand

    h = Hand("", True, np.array([x, 0.0, 2.0]), np.array([x, 0.0, 2.0]))
    h.tip = h.p_camera.copy()
    for k, v in kw.items():
        setattr(h, k, v)
    return h


def test_the_choice_drops_what_the_ranker_doubts_and_the_rules_the_legs_band():
    """`hand_search.choose`: by the ranker's log-odds, highest first, none under the
    config's floor; by the rules, never a candidate on the legs' band (what they took
    before those candidates were weighed at all)."""
    from perception.hands import TrackerConfig
    from perception.hands.search import choose

    cfg = TrackerConfig()
    a, b, c = _cand(0.0), _cand(0.5, leg_band=True), _cand(-0.5)
    no_tips = np.zeros((0, 0))
    got = choose([a, b, c], no_tips, {}, cfg, [cfg.min_hand_log_odds - 0.1, 3.0, 1.0])
    assert got == [b, c]  # a is doubted; the ranker may take a hand on the band
    assert choose([a, b, c], no_tips, {}, cfg) == [a, c]  # the rules never take b
    assert choose([b], no_tips, {}, cfg) == []
