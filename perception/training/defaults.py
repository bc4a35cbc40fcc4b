"""The default models (posture, hand centre, hand candidates, assembly, five-state):
shipped, else trained on first use.

The package ships the five trained by this code (`perception/models/`, made by
`gesturearm models --retrain --into perception/models`): a fresh install runs
the demo and the tests without minutes of training first. A model is looked up
in the cache `$GESTUREARM_CACHE` (default `~/.cache/gesturearm`), then among the
shipped ones, and trained (and cached) when neither has it. Files are named by
model format and render version, so a change retrains instead of loading an old
model (and a test fails until the shipped ones are made again). Every model is stored
by `perception.models` (arrays + JSON; loading one runs no code).
"""

from __future__ import annotations

import fcntl
import os
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from perception.errors import PerceptionError
from perception.hands import TRACKER_VERSION
from perception.models import SHIPPED_DIR, store
from perception.posture.classifier import PostureClassifier
from perception.posture.features import FEATURE_FORMAT
from perception.synthetic.noise import TofNoise
from perception.synthetic.scene import RENDER_VERSION
from perception.training.crops import tracked_crops

if TYPE_CHECKING:
    from perception.hands.centre import CentreModel


def cache_dir() -> Path:
    """Where trained default models are kept."""
    return Path(os.environ.get("GESTUREARM_CACHE", Path.home() / ".cache" / "gesturearm"))


def _use_shipped() -> bool:
    """False while `gesturearm models --retrain` makes them (inherited by its workers)."""
    return os.environ.get("GESTUREARM_SHIPPED_MODELS", "1") != "0"


FIVE_STATE_VERSION = 4  # bump when the training data or the classifier's inputs change


def model_file(name: str) -> str:
    """The file stem of default model `name` (posture, centre, candidates, assembly,
    five-state) of this code: its `.npz` and `.json` files carry it.
    """
    if name == "posture":
        return (f"posture_shape_svm_v{PostureClassifier.FORMAT}_f{FEATURE_FORMAT}_t{TRACKER_VERSION}"
                f"_r{RENDER_VERSION}")
    if name == "assembly":
        from perception.assembly.hmm import FEATURE_VERSION, AssemblyClassifier
        from perception.training.assembly_data import TopView

        return (f"assembly_hmm_v{AssemblyClassifier.FORMAT}_f{FEATURE_VERSION}_{TopView().resolution}"
                f"_r{RENDER_VERSION}")
    if name == "centre":
        from perception.hands.centre import CentreModel

        return f"centre_hgb_v{CentreModel.FORMAT}_f{FEATURE_FORMAT}_t{TRACKER_VERSION}_r{RENDER_VERSION}"
    if name == "candidates":
        from perception.hands.candidates import CandidateModel

        return f"candidates_hgb_v{CandidateModel.FORMAT}_t{TRACKER_VERSION}_r{RENDER_VERSION}"
    if name == "hand-pixels":
        from perception.hands.pixels import HandPixelModel

        return f"hand_pixels_et_v{HandPixelModel.FORMAT}_t{TRACKER_VERSION}"
    if name == "five-state":
        from perception.gestures.five_state import FiveStateClassifier

        return (f"five_state_depth_v{FiveStateClassifier.FORMAT}_d{FIVE_STATE_VERSION}_t{TRACKER_VERSION}"
                f"_r{RENDER_VERSION}")
    raise ValueError(f"unknown model {name!r}")


def posture_model_path() -> Path:
    """The default posture model's file (for a process that loads it by path): the cached
    one, else the shipped one.
    """
    cached = cache_dir() / model_file("posture")
    shipped = SHIPPED_DIR / cached.name
    return shipped if not store.exists(cached) and store.exists(shipped) and _use_shipped() else cached


def default_posture_model(operators: int = 48, frames: int = 24) -> PostureClassifier:
    """Load the cached default `shape_svm` model, or train and cache it (~2 min here):
    the tracked hands of `operators` x `frames` synthetic frames at 224x171 and 320x240,
    each at 0, 5 and 10 mm of depth noise; depth crops, and the SVM that also reads the
    amplitude crops.
    """
    path = cache_dir() / model_file("posture")

    def train():
        crops = _synthetic_crops(("224x171", "320x240"), operators, frames, 3, "posture crops")
        clf = PostureClassifier("shape_svm").fit([c.depth for c in crops], [c.posture for c in crops],
                                                 amplitudes=[c.amplitude for c in crops])
        clf.meta["source"] = (f"synthetic, {operators} operators x {frames} frames x 2 resolutions"
                              " x noise 0, 5, 10 mm")
        return clf

    return _load_or_train(path, PostureClassifier, "posture", "synthetic crops", train)


def _synthetic_crops(resolutions, operators: int, frames: int, seed: int, desc: str,
                     candidates: list | None = None) -> list:
    """`tracked_crops` of operators 0..`operators`-1 at each resolution and noise 0, 5, 10 mm
    (and their candidates, appended to `candidates`).
    """
    from tqdm import tqdm

    crops = []
    runs = [(res, mm) for res in resolutions for mm in (0.0, 5.0, 10.0)]
    for res, mm in tqdm(runs, desc=desc, unit="run", file=sys.stderr):
        crops += list(tracked_crops(list(range(operators)), frames, res, TofNoise.at_mm(mm), seed=seed,
                                    candidates=candidates))
    return crops


def _save(path: Path, model, what: str):
    """`model.save(path)`, or a warning when the cache cannot be written; the model."""
    try:
        model.save(path)
    except OSError as exc:
        print(f"could not cache the {what} model ({exc}); it will be retrained next time",
              file=sys.stderr)
    return model


def default_centre_model(operators: int = 48, frames: int = 24):
    """Load the cached default hand-centre model (`perception.hands.centre`), or train and
    cache it (~4 min here): the tracked hands of `operators` x `frames` synthetic frames at
    each resolution and at 0, 5 and 10 mm of depth noise, against their true centres.
    """
    from perception.hands.centre import CentreModel

    path = cache_dir() / model_file("centre")

    def train():
        from perception.synthetic.scene import RESOLUTIONS

        model = train_centre(_synthetic_crops(RESOLUTIONS, operators, frames, 5, "hand centres"))
        model.meta["source"] = (f"synthetic, {operators} operators x {frames} frames x "
                                f"{len(RESOLUTIONS)} resolutions x noise 0, 5, 10 mm")
        return model

    return _load_or_train(path, CentreModel, "hand-centre", "synthetic hands", train)


def default_candidate_model(operators: int = 48, frames: int = 16):
    """Load the cached default hand-candidate ranking (`perception.hands.candidates`), or
    train and cache it (~3 min here): every candidate the tracker weighs in `operators` x
    `frames` synthetic frames at each resolution and at 0, 5 and 10 mm of depth noise,
    labelled by the renderer's true hand centres.
    """
    from perception.hands.candidates import CandidateModel
    from perception.synthetic.scene import RESOLUTIONS

    path = cache_dir() / model_file("candidates")

    def train():
        rows: list = []
        _synthetic_crops(RESOLUTIONS, operators, frames, 7, "hand candidates", rows)
        model = train_ranker(rows)
        model.meta["source"] = (f"synthetic, {operators} operators x {frames} frames x "
                                f"{len(RESOLUTIONS)} resolutions x noise 0, 5, 10 mm")
        return model

    return _load_or_train(path, CandidateModel, "hand-candidate", "synthetic frames", train)


def default_hand_pixel_model(operators: int = 48, frames: int = 6):
    """Load the cached or shipped hand-pixel forest (`perception.hands.pixels`), or train and
    cache one on synthetic frames only (~4 min here: `operators` x `frames` frames x 3
    resolutions x noise 0, 5, 10 mm). The shipped one was also trained on real recordings
    (`gesturearm train hand-pixels --real DIR`, see its `.json`), which this code cannot
    remake without them: it is not among `DEFAULT_MODELS` for `models --retrain`.
    """
    from perception.hands.pixels import HandPixelModel
    from perception.synthetic.scene import RESOLUTIONS
    from perception.training.hand_pixels import Rows, synthetic_rows, train_hand_pixels

    def train():
        model = HandPixelModel()
        rows = synthetic_rows(operators, frames, RESOLUTIONS, model.offsets_, Rows())
        model = train_hand_pixels(model, rows)
        model.meta["source"] = (f"synthetic only, {operators} operators x {frames} frames x "
                                f"{len(RESOLUTIONS)} resolutions x noise 0, 5, 10 mm")
        return model

    return _load_or_train(cache_dir() / model_file("hand-pixels"), HandPixelModel, "hand-pixel",
                          "synthetic frames", train)


def train_ranker(rows):
    """A candidate model trained on `tracked_crops`' candidate rows (features, distance to
    the nearest true hand [m]): a hand within `candidate_model.HAND_RADIUS_M`.
    """
    from perception.hands.candidates import HAND_RADIUS_M, CandidateModel

    return CandidateModel().fit(np.array([x for x, _ in rows]),
                                np.array([d for _, d in rows]) < HAND_RADIUS_M)


def train_centre(crops) -> CentreModel:
    """A centre model trained on `tracked_crops` samples (their hands and true centres)."""
    from perception.hands.centre import CentreModel
    from perception.posture.features import shape_features

    return CentreModel().fit(np.array([shape_features(c.depth) for c in crops]),
                             [c.hand for c in crops], np.array([c.centre_camera for c in crops]))


def _loaded(cls, path: Path):
    """`cls.load(path)`, or None when the model is missing, stale or broken (then it is
    trained again).
    """
    if not store.exists(path):
        return None
    try:
        return cls.load(path)
    except PerceptionError:  # a stale or broken cache: retrain
        return None


def default_assembly_model(operators: int = 8, repeats: int = 2):
    """Load the cached default assembly classifier (k-means + HMMs on top-view depth routes),
    or render, track and train it (~3 min here) and cache it.
    """
    from tqdm import tqdm

    from perception.assembly.hmm import AssemblyClassifier
    from perception.training.assembly_data import TopView, depth_performances

    view = TopView()

    def train():
        perf = []
        for o in tqdm(range(operators), desc="render + track", unit="operator", file=sys.stderr):
            perf += depth_performances(o, repeats, view, any_speed=True)
        clf = AssemblyClassifier().fit(perf)
        clf.meta = {"source": f"synthetic top view {view.resolution} at {view.fps:g} Hz, "
                              f"{operators} operators x {repeats} performances per gesture"}
        return clf

    return _load_or_train(cache_dir() / model_file("assembly"), AssemblyClassifier, "assembly",
                          "rendered top-view operators", train)


def default_five_state_model(operators: int = 10):
    """Load the cached default five-state classifier, or train and cache it.

    Trained, as it will run, on arm angles measured through depth: scripted right-arm
    gestures of `operators` synthetic operators, each followed by a hand-guiding arm
    (labelled idle, so that steering is not read as a gesture), rendered with ToF noise,
    tracked, and estimated by the particle filter (~1 min on 2 cores). Without the RBF
    feedback: on depth angles it scores better than with it (`gesturearm eval gestures`).
    """
    from perception.gestures.five_state import FiveStateClassifier, FiveStateConfig
    from perception.training.arm_gesture_data import depth_gesture_set, filled

    def train():
        seqs = depth_gesture_set(range(operators), n_gestures=4, steering_frames=240)
        clf = FiveStateClassifier(FiveStateConfig(feedback=False)).fit(
            [(filled(s.q_pf), s.labels) for s in seqs])
        clf.meta = {"source": f"front view 224x171, 5 mm noise, {operators} operators, "
                              "particle-filter angles, 4 gestures + steering each"}
        return clf

    path = cache_dir() / model_file("five-state")
    return _load_or_train(path, FiveStateClassifier, "five-state gesture", "rendered operators", train)


def _load_or_train(path: Path, cls, what: str, data: str, train):
    """`cls.load(path)`, or the shipped model of that name, or else `train()`'s, saved at
    `path`. Processes sharing the cache train a model once: the first takes a lock beside
    the file, the others wait for it and load what it stored.
    """
    obj = _loaded(cls, path)
    if obj is None and _use_shipped():
        obj = _loaded(cls, SHIPPED_DIR / path.name)
    if obj is not None:
        return obj
    with _lock(path):
        obj = _loaded(cls, path)  # trained while we waited for the lock
        if obj is not None:
            return obj
        print(f"training the default {what} model on {data} -> {path}", file=sys.stderr)
        return _save(path, train(), what)


@contextmanager
def _lock(path: Path):
    """An exclusive lock on `path`.lock (none where the cache folder cannot be written)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        f = open(path.with_name(path.name + ".lock"), "w")  # noqa: SIM115 - closed below
    except OSError:
        yield
        return
    try:
        fcntl.flock(f, fcntl.LOCK_EX)
        yield
    finally:
        f.close()  # releases the lock


DEFAULT_MODELS = {"posture": default_posture_model, "centre": default_centre_model,
                  "candidates": default_candidate_model, "assembly": default_assembly_model,
                  "five-state": default_five_state_model}


def check_names(names: list[str]) -> None:
    """Raise ValueError naming the unknown ones among `names` and the known ones."""
    unknown = [n for n in names if n not in DEFAULT_MODELS]
    if unknown:
        raise ValueError(f"unknown model(s) {unknown}; available: {sorted(DEFAULT_MODELS)}")


def warm(names: list[str] | None = None, jobs: int = 1) -> dict[str, str]:
    """Train (or just load) the default models `names` (default: all), `jobs` processes at
    a time; returns name -> the class of the model now in the cache.
    """
    names = list(DEFAULT_MODELS) if names is None else names
    check_names(names)
    if jobs <= 1 or len(names) <= 1:
        return {n: _warm_one(n) for n in names}
    from concurrent.futures import ProcessPoolExecutor

    # the longest first: the assembly model takes about as long as the two others together
    order = sorted(names, key=("assembly", "centre", "candidates", "five-state", "posture").index)
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {n: pool.submit(_warm_one, n) for n in order}
        return {n: futures[n].result() for n in names}


def _warm_one(name: str) -> str:
    return type(DEFAULT_MODELS[name]()).__name__
