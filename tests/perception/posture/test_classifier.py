"""Palm/fist classifiers: held-out operators, any crop, persistence, the folder CLI."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from perception.errors import PerceptionError
from perception.posture.classifier import PostureClassifier
from perception.training.crops import tracked_crops
from tests.conftest import ROOT as PROJECT_ROOT

ROOT = str(PROJECT_ROOT)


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
    path = tmp_path / "m.npz"
    clf.save(path)
    again = PostureClassifier.load(path)
    crops = [c.depth for c in test]
    assert again.predict_many(crops) == clf.predict_many(crops)
    assert again.meta["trained_on"] == len(train)


def test_loading_something_else_is_a_clear_error(tmp_path, posture_model):
    """Another kind of model, another format, an old pickle: errors that name the file."""
    from perception.hands import CentreModel

    with pytest.raises(PerceptionError, match="not a centre model"):
        CentreModel.load(posture_model.save(tmp_path / "p"))
    old = tmp_path / "m.joblib"
    old.write_bytes(b"\x80\x04K\x01.")  # a pickle: never unpickled
    with pytest.raises(PerceptionError, match="pickled models .* are not read"):
        PostureClassifier.load(old)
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
    r = run("train", "posture", "--data", str(tmp_path / "train"), "--out", str(tmp_path / "m.npz"))
    assert r.returncode == 0, r.stderr
    r = run("eval", "posture", "--model", str(tmp_path / "m.npz"), "--data",
            str(tmp_path / "test"), "--json", str(tmp_path / "eval.json"))
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "eval.json").read_text())
    assert set(res) >= {"accuracy", "per_class"} and res["skipped_files"] == 1
    assert res["per_class"]["palm"] >= 0.85 and res["per_class"]["fist"] >= 0.85
    r = run("train", "posture", "--data", str(tmp_path / "nowhere"), "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "nowhere" in r.stderr


def test_orientation_histograms_match_opencv_sobel_and_numpy():
    """The compiled histograms against OpenCV's Sobel (reflected borders) and numpy's
    arctan2 and bincount, on binary masks and grey images of odd sizes and cells."""
    import cv2

    from perception.kernels.posture import orientation_histograms

    rng = np.random.default_rng(0)
    for t in range(200):
        h, w = (int(v) for v in rng.integers(2, 70, 2))
        img = rng.random((h, w)).astype(np.float32)
        if t % 2:
            img = (img > 0.5).astype(np.float32)
        cell, bins = int(rng.integers(2, 20)), int(rng.integers(4, 17))
        gx = cv2.Sobel(img.astype(np.float64), cv2.CV_64F, 1, 0)
        gy = cv2.Sobel(img.astype(np.float64), cv2.CV_64F, 0, 1)
        mag = np.hypot(gx, gy)
        e = mag > 0
        b = np.minimum(((np.arctan2(gy[e], gx[e]) % np.pi) / np.pi * bins).astype(int), bins - 1)
        kc, kr = -(-w // cell), -(-h // cell)
        block = (np.arange(h)[:, None] // cell) * kc + np.arange(w)[None, :] // cell
        expected = np.bincount(block[e] * bins + b, weights=mag[e], minlength=kr * kc * bins)
        np.testing.assert_allclose(orientation_histograms(img, cell, bins), expected, atol=1e-9)


def test_the_mask_the_pipeline_classifies_is_the_one_a_depth_crop_gives():
    """The pipeline classifies a hand from its pixels (`hand_crop_mask`, `predict_pixels`);
    that must be the mask `predict` finds in the hand's depth crop (`hand_crop`, zero
    background), the crops the models are trained on."""
    from perception.hands import HandTracker
    from perception.posture.features import hand_crop, hand_crop_mask, hand_mask
    from perception.synthetic.poses import sample_front
    from perception.synthetic.scene import SceneConfig, SceneRenderer
    from perception.training.crops import operator

    rng = np.random.default_rng(4)
    tracker, n = HandTracker(), 0
    for k in range(12):
        op = operator(20 + k)
        s = sample_front(rng, "224x171", op)
        frame = SceneRenderer(s.camera, SceneConfig()).render(op, s.pose, rng=rng).frame
        tracker.reset()
        for hand in tracker.update(frame).hands.values():
            if hand.detected:
                n += 1
                expected = hand_mask(hand_crop(frame.depth, *hand.pixels))
                np.testing.assert_array_equal(hand_crop_mask(frame.depth.shape, *hand.pixels),
                                              expected)
    assert n >= 12


def test_the_svm_without_sklearn_gives_sklearns_decision_values(posture_model):
    """shape_svm evaluates its scaler + RBF SVM in numpy (sklearn's call costs ~0.3 ms),
    for the crops of `predict` and the pixels of `predict_pixels`: sklearn's own values."""
    crops = [c.depth for c in tracked_crops([7], 6, "224x171", seed=3)]
    X = posture_model.features(crops)
    scaler, svc = posture_model._sklearn["svm"]
    expected = svc.decision_function(scaler.transform(X))
    np.testing.assert_allclose(posture_model._margin(X), expected, rtol=1e-9, atol=1e-9)
    for crop, e in zip(crops, expected):
        rows, cols = np.nonzero(crop)  # the crop as a whole image: its hand's pixels
        label, conf = posture_model.predict_pixels(crop, rows, cols)
        assert label == ("palm" if e > 0 else "fist")
        assert conf == pytest.approx(1 / (1 + np.exp(-2 * abs(e))), rel=1e-9)


def test_the_amplitude_svm_is_used_with_an_amplitude_crop_and_saved(split, tmp_path):
    """Trained with amplitude crops, shape_svm keeps its depth SVM for crops that come
    without one; both tell palm from fist on operators never seen, and both are saved."""
    train, test = split
    clf = PostureClassifier("shape_svm").fit([c.depth for c in train], [c.posture for c in train],
                                             amplitudes=[c.amplitude for c in train])
    assert clf.uses_amplitude and clf.meta["with_amplitude"]
    y = np.array([c.posture for c in test])
    depths, amps = [c.depth for c in test], [c.amplitude for c in test]
    with_amp = np.array(clf.predict_many(depths, amps))
    depth_only = np.array(clf.predict_many(depths))
    for pred in (with_amp, depth_only):
        for label in ("palm", "fist"):
            assert np.mean(pred[y == label] == label) >= 0.9
    assert not np.array_equal(clf.features(depths[:5], amps[:5]), clf.features(depths[:5]))
    path = tmp_path / "m.npz"
    clf.save(path)
    again = PostureClassifier.load(path)
    assert again.uses_amplitude and again.predict_many(depths, amps) == list(with_amp)
    with pytest.raises(PerceptionError, match="amplitude crop is"):
        clf.predict(depths[0], amps[0][:-1])
    with pytest.raises(PerceptionError, match="one per crop"):
        PostureClassifier("shape_svm").fit(depths, list(y), amplitudes=amps[:3])


def test_the_compiled_relief_fits_what_numpys_least_squares_fit():
    """`posture_kernels.relief` (plane and quadric fits, percentiles) against numpy's
    lstsq and percentile on the same pixels."""
    from perception.kernels.posture import relief

    rng = np.random.default_rng(5)
    # the last two are rank-deficient (one image row; two rows: no y^2 apart from y): the
    # normal equations cannot be solved there, the kernel falls back to least squares
    for n, n_rows in ((6, 30), (40, 30), (400, 30), (12, 1), (20, 2)):
        rows = rng.integers(0, n_rows, n)
        cols = rng.integers(0, 25, n)
        z = 1.5 + 0.01 * rows + 0.002 * cols ** 2 + 0.003 * rng.standard_normal(n)
        unit = np.sqrt(n)
        x, y = (cols - cols.mean()) / unit, (rows - rows.mean()) / unit
        A = np.column_stack([x, y, np.ones(n), x * x, y * y, x * y])
        quad = np.linalg.lstsq(A, z, rcond=None)[0]
        plane = np.linalg.lstsq(A[:, :3], z, rcond=None)[0]
        lo, mid, hi = np.percentile(z, (10, 50, 90))
        expected = [np.sqrt(np.mean((z - A[:, :3] @ plane) ** 2)), hi - lo, quad[3] + quad[4],
                    np.hypot(quad[0], quad[1]), mid, np.sqrt(np.mean((z - A @ quad) ** 2))]
        np.testing.assert_allclose(relief(rows, cols, z), expected, rtol=1e-9, atol=1e-12)
