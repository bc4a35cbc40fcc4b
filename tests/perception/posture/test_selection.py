"""Choosing the posture method on the user's folder: folds keep each person out of what they
are scored on, the choice is the best score, and on real photos of people's hands HOG + SVM,
chosen so, reads both classes."""

from __future__ import annotations

import numpy as np
import pytest

from perception.posture import selection
from perception.posture.classifier import PostureClassifier
from perception.posture.folders import load_posture_folder, load_posture_folder_named
from tests.conftest import SHARED_DATA

HANDS = SHARED_DATA / "hands_rgb"


def test_a_files_person_is_its_name_up_to_the_first_separator():
    assert selection.person_groups(["anna_001.png", "bob-7.jpg", "carl 3.png", "solo.png"]) == \
        ["anna", "bob", "carl", "solo.png"]


def test_no_fold_scores_a_person_the_method_was_trained_on(monkeypatch):
    rng = np.random.default_rng(0)
    crops, labels, groups = [], [], []
    for person in range(6):
        for label in ("palm", "fist") * 4:
            crop = rng.uniform(1, 2, (12, 12)).astype(np.float32)
            crop[0, 0] = person  # who it is, read back by the spy below
            crops.append(crop)
            labels.append(label)
            groups.append(f"p{person}")
    seen = []

    class Spy(PostureClassifier):
        def fit(self, crops, labels, progress=None, amplitudes=None):
            self._people = {int(c[0, 0]) for c in crops}
            return self

        def predict_many(self, crops, amplitudes=None):
            seen.append((self._people, {int(c[0, 0]) for c in crops}))
            return ["palm"] * len(crops)  # every hand a palm: the worse class's recall is 0

    monkeypatch.setattr(selection, "PostureClassifier", Spy)
    cv = selection.cross_validate(crops, labels, groups, methods=("shape_svm",), folds=3)
    assert cv["folds"] == 3 and len(seen) == 3 and cv["grouped_by_person"]
    assert all(not (trained & tested) for trained, tested in seen)
    assert set().union(*(tested for _, tested in seen)) == set(range(6))
    assert cv["methods"]["shape_svm"]["score"] == 0.0 and cv["methods"]["shape_svm"]["palm"] == 1.0


def test_the_choice_is_the_best_score_and_a_tie_goes_to_the_first_method():
    cv = {"methods": {"sift_bow_svm": {"score": 0.9}, "shape_svm": {"score": 0.95},
                      "hog_svm": {"score": 0.95}}}
    assert selection.choose_method(cv) == "shape_svm"
    cv["methods"]["hog_svm"]["score"] = 0.97
    assert selection.choose_method(cv) == "hog_svm"


def test_one_person_is_no_ground_for_a_choice():
    with pytest.raises(selection.PerceptionError, match="at least 2 persons"):
        selection.cross_validate([np.ones((8, 8))] * 4, ["palm", "fist"] * 2, ["a"] * 4)


@pytest.mark.skipif(not (HANDS / "train").is_dir(), reason="shared hands_rgb photos not present")
def test_on_real_photos_hog_svm_reads_palms_and_fists_of_the_test_split():
    crops, labels, _, names = load_posture_folder_named(HANDS / "train")
    assert len(set(selection.person_groups(names))) > 20
    clf = PostureClassifier("hog_svm").fit(crops, labels)
    test, y, _ = load_posture_folder(HANDS / "test")
    pred, y = np.array(clf.predict_many(test)), np.array(y)
    for label in ("palm", "fist"):
        assert np.mean(pred[y == label] == label) >= 0.99, label
