"""The hand-pixel forest: its kernel gives scikit-learn's probabilities, its file is data,
and on real Kinect recordings of people it never saw it removes the false hands (feet,
knees, hips) without losing the raised ones."""

from __future__ import annotations

import json

import numpy as np
import pytest

from perception.hands.pixels import HandPixelModel
from perception.kernels import pixels as pk
from perception.models import ModelFileError
from perception.sources.frame import Intrinsics
from tests.conftest import SHARED_DATA

UTD = SHARED_DATA / "utdmhad"


def _blob_image(rng):
    """A body-like blob at 2 m with a small 'hand' blob 30 cm nearer; labels per pixel."""
    depth = np.zeros((120, 160), np.float32)
    depth[30:110, 50:90] = 2.0 + rng.normal(0, 0.003, (80, 40))
    depth[20:32, 100:112] = 1.7
    fg = depth > 0
    rows, cols = np.nonzero(fg)
    hand = (rows < 32) & (cols >= 100)
    return depth, fg, rows, cols, hand


def _fitted(rng, **kw):
    depth, fg, rows, cols, hand = _blob_image(rng)
    model = HandPixelModel(n_pairs=40, radius_m=0.3, n_trees=3, max_depth=8, min_samples_leaf=2, **kw)
    X = pk.pair_features(depth, fg, rows, cols, depth[rows, cols].astype(np.float64), model.offsets_,
                         200.0, 200.0)
    return model.fit(X, hand), X, (depth, fg, rows, cols, hand)


def test_the_kernel_walks_the_trees_as_scikit_learn_predicts():
    rng = np.random.default_rng(0)
    model, X, (depth, fg, rows, cols, hand) = _fitted(rng)
    k = Intrinsics(200.0, 200.0, 80.0, 60.0, 160, 120)
    p = model.probability(depth, fg, rows, cols, depth[rows, cols], k)
    np.testing.assert_allclose(p, model._classifier.predict_proba(X)[:, 1], atol=1e-12)
    assert p[hand].mean() > 0.9 and p[~hand].mean() < 0.1


def test_probe_offsets_scale_with_range_so_a_farther_copy_reads_the_same():
    # the same scene twice as far, the image shrunk by two: the features are unchanged
    depth = np.zeros((64, 64), np.float32)
    depth[16:48, 16:48] = 1.0
    depth[16:24, 40:48] = 0.8
    far = np.zeros((32, 32), np.float32)
    far[8:24, 8:24] = 2.0
    far[8:12, 20:24] = 1.6
    # probes 10 cm right (on the nearer block) against 4 cm up, and 30 cm left (off the body)
    offs = np.array([[0.1, 0.0, 0.0, -0.04], [-0.3, 0.0, 0.0, 0.0]])
    one = np.array([1.0])
    a = pk.pair_features(depth, depth > 0, np.array([20]), np.array([30]), one, offs, 100.0, 100.0)
    b = pk.pair_features(far, far > 0, np.array([10]), np.array([15]), 2 * one, offs, 100.0, 100.0)
    np.testing.assert_allclose(a, [[0.8 - 1.0, pk.BACKGROUND_M - 1.0]], atol=1e-6)
    np.testing.assert_allclose(b, [[1.6 - 2.0, pk.BACKGROUND_M - 2.0]], atol=1e-6)  # same probes


def test_a_saved_forest_loads_as_data_and_a_broken_one_is_refused(tmp_path):
    model, _, (depth, fg, rows, cols, _) = _fitted(np.random.default_rng(1))
    path = model.save(tmp_path / "px")
    back = HandPixelModel.load(path)
    k = Intrinsics(200.0, 200.0, 80.0, 60.0, 160, 120)
    np.testing.assert_array_equal(back.probability(depth, fg, rows, cols, depth[rows, cols], k),
                                  model.probability(depth, fg, rows, cols, depth[rows, cols], k))
    arrays = dict(np.load(path))
    nodes = arrays["nodes"].copy()
    split = np.nonzero(nodes[:, 2] >= 0)[0][0]
    nodes[split, 2] = split  # a node that is its own child: the walk would never end
    np.savez(path, **(arrays | {"nodes": nodes}))
    with pytest.raises(ModelFileError, match="out of range"):
        HandPixelModel.load(path)
    header = json.loads(path.with_suffix(".json").read_text())
    assert header["kind"] == "hand_pixels"


@pytest.fixture(scope="module")
def held_out(tmp_path_factory):
    """UTD-MHAD recordings of subjects 5 and 6, kept out of the shipped forest's training
    (its .json says which subjects it saw): baseball swings and crossed arms, the worst
    recordings without the forest.
    """
    from perception.sources.utdmhad import import_utdmhad

    if not (UTD / "Depth").is_dir():
        pytest.skip("shared UTD-MHAD recordings not present")
    tmp = tmp_path_factory.mktemp("utd")
    src = tmp / "src"
    for sub in ("Depth", "Skeleton"):
        (src / sub).mkdir(parents=True)
    for a, s in ((14, 5), (14, 6), (6, 5), (6, 6)):
        for sub, kind in (("Depth", "depth"), ("Skeleton", "skeleton")):
            (src / sub / f"a{a}_s{s}_t1_{kind}.mat").symlink_to(UTD / sub / f"a{a}_s{s}_t1_{kind}.mat")
    import_utdmhad(src, tmp / "rec")
    return tmp / "rec"


def _pooled(root, pixels, **config):
    from perception.eval.real import evaluate_real
    from perception.hands import TrackerConfig
    from perception.pipeline import Perception
    from perception.training.defaults import default_candidate_model, default_centre_model

    per = Perception(centre=default_centre_model(), ranker=default_candidate_model(), pixels=pixels,
                     config=TrackerConfig(**config))
    return evaluate_real(root, per)["pooled"]


def test_on_held_out_people_the_forest_removes_false_hands_and_keeps_raised_ones(held_out):
    from perception.training.defaults import default_hand_pixel_model

    pixels = default_hand_pixel_model()
    assert not {5, 6} & set(pixels.meta.get("subjects", []))
    without, with_ = _pooled(held_out, None), _pooled(held_out, pixels)
    assert without["false_hands_per_frame"] > 0.15  # the failure this forest is for
    assert with_["false_hands_per_frame"] < 0.5 * without["false_hands_per_frame"]
    assert with_["detection_10cm"] >= without["detection_10cm"] - 0.03


def test_the_forests_modes_find_hands_held_before_the_chest(held_out):
    """Crossed arms: the hands lie on the chest at the body's depth, no end of the body."""
    from perception.training.defaults import default_hand_pixel_model

    pixels = default_hand_pixel_model()
    crossed = held_out.parent / "crossed"
    crossed.mkdir(exist_ok=True)
    for f in held_out.glob("a06_*"):
        (crossed / f.name).symlink_to(f)
    veto_only = _pooled(crossed, pixels)
    modes = _pooled(crossed, pixels, pixel_mode_min_mass=4.0)
    assert modes["detection_10cm"] >= veto_only["detection_10cm"] + 0.10
    assert modes["false_hands_per_frame"] <= 0.1


def test_training_rows_come_from_the_tracked_body_and_the_renderers_hands():
    from perception.training.hand_pixels import Rows, subject_of, synthetic_rows, train_hand_pixels

    model = HandPixelModel(n_pairs=30, n_trees=2, max_depth=6)
    rows = synthetic_rows(3, 2, ("224x171",), model.offsets_, Rows(), others=40)
    X, y, group = rows.arrays()
    assert X.shape == (len(y), 30) and set(np.unique(group)) <= {-1, -2, -3}
    assert 50 <= y.sum() < len(y)  # hand pixels of every frame and 40 others each
    model = train_hand_pixels(model, rows)
    assert model.meta["synthetic_pixels"] == len(y) and model.meta["real_pixels"] == 0
    assert subject_of("a14_s6_t1") == 6 and subject_of("take1") == 0
