"""The stored inference blocks give what the libraries that fitted them give."""

from __future__ import annotations

import numpy as np
import pytest
from hmmlearn.hmm import CategoricalHMM
from sklearn.cluster import KMeans
from sklearn.linear_model import LogisticRegression
from sklearn.neural_network import MLPClassifier
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from perception.models.numeric import (
    DiscreteHmm,
    Logistic,
    Mlp,
    Nearest,
    RbfSvm,
    Standardizer,
    scale_gamma,
)

RNG = np.random.default_rng(5)


def _blobs(n_classes, n=60, d=6):
    X = np.vstack([RNG.normal(c, 1.2, (n, d)) for c in range(n_classes)])
    return X, np.repeat(np.arange(n_classes), n)


@pytest.mark.parametrize("n_classes", [2, 3, 5])
def test_the_rbf_svm_predicts_as_sklearn_and_its_binary_decision_matches(n_classes):
    X, y = _blobs(n_classes)
    Z = StandardScaler().fit_transform(X)
    gamma = scale_gamma(Z)
    svc = SVC(C=10.0, gamma=gamma).fit(Z, y)
    assert gamma == pytest.approx(SVC(gamma="scale").fit(Z, y)._gamma, rel=1e-12)
    svm = RbfSvm.read(RbfSvm.of(svc, gamma).arrays("s"), "s")
    T = RNG.normal(n_classes / 2, 2.0, (400, X.shape[1]))
    np.testing.assert_array_equal(svm.predict_index(T), svc.predict(T))
    if n_classes == 2:
        np.testing.assert_allclose(svm.decision(T), svc.decision_function(T), rtol=1e-9, atol=1e-9)


def test_the_standardiser_kmeans_mlp_and_logistic_match_sklearn():
    X, y = _blobs(4)
    sc = StandardScaler().fit(X)
    np.testing.assert_allclose(Standardizer.of(sc)(X), sc.transform(X), rtol=1e-12)
    km = KMeans(7, n_init=2, random_state=0).fit(X)
    np.testing.assert_array_equal(Nearest.of(km).predict(X), km.predict(X))
    mlp = MLPClassifier((16, 8), max_iter=2000, random_state=0).fit(sc.transform(X), y)
    np.testing.assert_allclose(Mlp.read(Mlp.of(mlp).arrays()).proba(sc.transform(X)),
                               mlp.predict_proba(sc.transform(X)), rtol=1e-9, atol=1e-12)
    for labels in (y, y % 2):
        lr = LogisticRegression(max_iter=1000).fit(X, labels)
        np.testing.assert_allclose(Logistic.of(lr).proba(X), lr.predict_proba(X), rtol=1e-9, atol=1e-12)


def test_the_discrete_hmm_log_likelihood_is_hmmlearns():
    seqs = [RNG.integers(0, 6, int(n)) for n in RNG.integers(5, 40, 12)]
    m = CategoricalHMM(3, n_features=6, n_iter=20, random_state=0, emissionprob_prior=1.01)
    m.fit(np.concatenate(seqs)[:, None], [len(s) for s in seqs])
    hmm = DiscreteHmm.of(m)
    for s in seqs:
        assert hmm.log_likelihood(s) == pytest.approx(m.score(s[:, None]), rel=1e-10)
    with pytest.raises(ValueError, match="symbols must lie in"):
        hmm.log_likelihood(np.array([0, 6]))
