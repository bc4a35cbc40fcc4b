"""The learnt hand centre: against the renderer's true centres on operators never seen,
its compiled trees against scikit-learn's own predictions, persistence."""

from __future__ import annotations

import json

import numpy as np
import pytest

from perception.errors import PerceptionError
from perception.hands import apply_surface_bias
from perception.hands.centre import CentreModel, geometry, view_frame
from perception.posture.features import shape_features
from perception.synthetic.noise import TofNoise
from perception.training.crops import tracked_crops
from perception.training.defaults import train_centre


@pytest.fixture(scope="module")
def split():
    train = [c for mm in (0.0, 0.005, 0.01) for c in tracked_crops(
        list(range(32)), 16, "224x171", TofNoise(sigma_1m=mm) if mm else TofNoise.clean(), seed=31)]
    test = list(tracked_crops(list(range(1000, 1016)), 16, "224x171", TofNoise(sigma_1m=0.005),
                              seed=32))
    return train, test


@pytest.fixture(scope="module")
def model(split):
    return train_centre(split[0])


def _errors_mm(test, centre_of) -> np.ndarray:
    return np.array([np.linalg.norm(centre_of(c) - c.centre_camera) * 1e3 for c in test])


def test_the_learnt_centre_is_nearer_the_truth_than_the_constant_offset(split, model):
    """On operators never seen: the renderer's true centre against the learnt offset and
    the constant one (given the true posture, which the live rule has to guess)."""
    _, test = split
    assert len(test) >= 150

    def learnt(c):
        h = _copy(c.hand)
        model.place(h, shape_features(c.depth))
        return h.p_camera

    def constant(c):
        h = _copy(c.hand)
        apply_surface_bias(h, c.posture)
        return h.p_camera

    e_learnt, e_rule = _errors_mm(test, learnt), _errors_mm(test, constant)
    assert np.median(e_learnt) < np.median(e_rule)
    assert np.percentile(e_learnt, 90) < np.percentile(e_rule, 90)
    assert np.mean(e_learnt) < 0.9 * np.mean(e_rule)


def _copy(hand):
    import copy

    return copy.copy(hand)


def test_the_compiled_trees_give_sklearns_predictions(split, model):
    """`tree_kernels` walks the flattened trees; scikit-learn's predict is the truth,
    also for a feature that is NaN (sent where sklearn sends it)."""
    _, test = split
    rows = []
    for c in test[:40]:
        rows.append(np.concatenate([shape_features(c.depth), geometry(c.hand)]))
    X = np.array(rows)
    X[3, 5] = np.nan
    X[7, -1] = np.nan
    expected = np.stack([r.predict(X) for r in model._regressors], axis=1)
    got = np.stack([model.offset(shape_features(c.depth), c.hand)[0] for c in test[:40]])
    np.testing.assert_allclose(got[[i for i in range(40) if i not in (3, 7)]],
                               expected[[i for i in range(40) if i not in (3, 7)]], atol=1e-12)
    from perception.kernels import trees as tree_kernels

    for i in (3, 7):
        np.testing.assert_allclose(tree_kernels.predict(model._flat, X[i]), expected[i], atol=1e-12)


def test_the_view_frame_is_orthonormal_with_the_ray_first(split):
    for c in split[1][:30]:
        f = view_frame(c.hand)
        np.testing.assert_allclose(f @ f.T, np.eye(3), atol=1e-12)
        ray = c.hand.p_surface / np.linalg.norm(c.hand.p_surface)
        np.testing.assert_allclose(f[0], ray, atol=1e-12)


def test_a_saved_model_places_hands_the_same_and_others_are_refused(split, model, tmp_path):
    _, test = split
    path = model.save(tmp_path / "centre")
    again = CentreModel.load(path)
    for c in test[:10]:
        x = shape_features(c.depth)
        np.testing.assert_array_equal(again.offset(x, c.hand)[0], model.offset(x, c.hand)[0])
    js = path.with_suffix(".json")
    header = json.loads(js.read_text())
    js.write_text(json.dumps(header | {"kind": "posture"}))
    with pytest.raises(PerceptionError, match="not a centre model"):
        CentreModel.load(path)
    js.write_text(json.dumps(header | {"requires": {"posture_format": 0}}))
    with pytest.raises(PerceptionError, match="this build computes"):
        CentreModel.load(path)
    with pytest.raises(PerceptionError, match="no centre model"):
        CentreModel.load(tmp_path / "missing")
    with pytest.raises(PerceptionError, match="wants"):
        model.offset(np.zeros(5), test[0].hand)
    with pytest.raises(PerceptionError, match="at least 20"):
        CentreModel().fit(np.zeros((3, 4)), [c.hand for c in test[:3]], np.zeros((3, 3)))
