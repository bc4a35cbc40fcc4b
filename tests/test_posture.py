"""Palm/fist classifiers: held-out operators, any crop, persistence, the folder CLI."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import joblib
import numpy as np
import pytest

from perception.datasets import tracked_crops
from perception.errors import PerceptionError
from perception.posture import PostureClassifier

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def split():
    train = list(tracked_crops(list(range(6)), 16, "224x171", seed=21))
    test = list(tracked_crops(list(range(500, 504)), 16, "224x171", seed=22))
    return train, test


@pytest.mark.parametrize("method, image", [("sift_bow_svm", "amplitude"), ("shape_svm", "depth")])
def test_both_classifiers_tell_palm_from_fist_on_operators_never_seen(split, method, image):
    train, test = split
    clf = PostureClassifier(method).fit([getattr(c, image) for c in train],
                                        [c.posture for c in train])
    pred = np.array(clf.predict_many([getattr(c, image) for c in test]))
    y = np.array([c.posture for c in test])
    for label in ("palm", "fist"):
        assert np.sum(y == label) >= 10
        assert np.mean(pred[y == label] == label) >= 0.9, (method, label)


def test_any_crop_is_accepted_and_a_saved_model_predicts_the_same(split, tmp_path):
    train, test = split
    clf = PostureClassifier("shape_svm").fit([c.depth for c in train], [c.posture for c in train])
    odd = [np.zeros((1, 1), np.uint8), np.zeros((3, 3), np.float32), np.full((9, 40), 7, np.uint16),
           (np.random.default_rng(0).random((60, 30)) * 255).astype(np.uint8),
           np.dstack([test[0].depth] * 3)]
    for crop in odd:
        label, conf = clf.predict(crop)
        assert label in ("palm", "fist") and 0.5 <= conf <= 1.0
    path = tmp_path / "m.joblib"
    clf.save(path)
    again = PostureClassifier.load(path)
    crops = [c.depth for c in test]
    assert again.predict_many(crops) == clf.predict_many(crops)
    assert again.meta["trained_on"] == len(train)


def test_loading_something_else_is_a_clear_error(tmp_path):
    path = tmp_path / "x.joblib"
    joblib.dump({"kind": "gestures"}, path)
    with pytest.raises(PerceptionError, match="not a posture model"):
        PostureClassifier.load(path)
    joblib.dump({"kind": "posture", "format": 999, "classes": ("fist", "palm")}, path)
    with pytest.raises(PerceptionError, match="format"):
        PostureClassifier.load(path)
    path.write_bytes(b"garbage")
    with pytest.raises(PerceptionError, match="not a readable model"):
        PostureClassifier.load(path)
    with pytest.raises(PerceptionError, match="both palm and fist"):
        PostureClassifier().fit([np.ones((5, 5))], ["palm"])


def test_export_train_and_eval_posture_commands_on_a_folder(tmp_path):
    run = lambda *a: subprocess.run([sys.executable, "-m", "scenarios.cli", *a], cwd=ROOT,  # noqa: E731
                                    capture_output=True, text=True, timeout=600,
                                    env={**os.environ, "PYTHONPATH": ROOT})
    r = run("export", "posture-data", "--out", str(tmp_path / "train"), "--operators", "4",
            "--frames", "12")
    assert r.returncode == 0, r.stderr
    r = run("export", "posture-data", "--out", str(tmp_path / "test"), "--operators", "2",
            "--first-operator", "300", "--frames", "12")
    assert r.returncode == 0, r.stderr
    (tmp_path / "test" / "palm" / "broken.png").write_bytes(b"not an image")
    r = run("train", "posture", "--data", str(tmp_path / "train"), "--out", str(tmp_path / "m.joblib"))
    assert r.returncode == 0, r.stderr
    r = run("eval", "posture", "--model", str(tmp_path / "m.joblib"), "--data",
            str(tmp_path / "test"), "--json", str(tmp_path / "eval.json"))
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "eval.json").read_text())
    assert set(res) >= {"accuracy", "per_class"} and res["skipped_files"] == 1
    assert res["per_class"]["palm"] >= 0.85 and res["per_class"]["fist"] >= 0.85
    r = run("train", "posture", "--data", str(tmp_path / "nowhere"), "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "nowhere" in r.stderr
