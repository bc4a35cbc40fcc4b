"""The default models (posture, hand centre, hand candidates, assembly, five-state):
shipped, else trained on first use.

The package ships the five trained by this code (`perception/models/`, made by
`gesturearm models --retrain --into perception/models`): a fresh install runs
the demo and the tests without minutes of training first. A model is looked up
in the cache `$GESTUREARM_CACHE` (default `~/.cache/gesturearm`), then among the
shipped ones, and trained (and cached) when neither has it. Files are named by
model format and render version, so a change retrains instead of loading an old
pickle (and a test fails until the shipped ones are made again).
"""

from __future__ import annotations

import fcntl
import os
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from perception.datasets import tracked_crops
from perception.noise import TofNoise
from perception.posture import MODEL_FORMAT, PostureClassifier
from perception.scene import RENDER_VERSION
from perception.tracker import TRACKER_VERSION

if TYPE_CHECKING:
    from perception.centre_model import CentreModel

SHIPPED_DIR = Path(__file__).resolve().parent / "models"


def cache_dir() -> Path:
    """Where trained default models are kept."""
    return Path(os.environ.get("GESTUREARM_CACHE", Path.home() / ".cache" / "gesturearm"))


def _use_shipped() -> bool:
    """False while `gesturearm models --retrain` makes them (inherited by its workers)."""
    return os.environ.get("GESTUREARM_SHIPPED_MODELS", "1") != "0"


FIVE_STATE_VERSION = 4  # bump when the training data or the classifier's inputs change


def model_file(name: str) -> str:
    """The file name of default model `name` (posture, centre, candidates, assembly,
    five-state) of this code.
    """
    if name == "posture":
        return f"posture_shape_svm_v{MODEL_FORMAT}_t{TRACKER_VERSION}_r{RENDER_VERSION}.joblib"
    if name == "assembly":
        from perception.assembly_depth import TopView
        from perception.assembly_hmm import FEATURE_VERSION

        return f"assembly_hmm_v{FEATURE_VERSION}_{TopView().resolution}_r{RENDER_VERSION}.joblib"
    if name == "centre":
        from perception.centre_model import MODEL_FORMAT as CENTRE_FORMAT

        return f"centre_hgb_v{CENTRE_FORMAT}_p{MODEL_FORMAT}_t{TRACKER_VERSION}_r{RENDER_VERSION}.joblib"
    if name == "candidates":
        from perception.candidate_model import MODEL_FORMAT as CANDIDATE_FORMAT

        return f"candidates_hgb_v{CANDIDATE_FORMAT}_t{TRACKER_VERSION}_r{RENDER_VERSION}.joblib"
    if name == "five-state":
        return f"five_state_depth_v{FIVE_STATE_VERSION}_t{TRACKER_VERSION}_r{RENDER_VERSION}.joblib"
    raise ValueError(f"unknown model {name!r}")


def posture_model_path() -> Path:
    """The default posture model's file (for a process that loads it by path): the cached
    one, else the shipped one.
    """
    cached = cache_dir() / model_file("posture")
    shipped = SHIPPED_DIR / cached.name
    return shipped if not cached.is_file() and shipped.is_file() and _use_shipped() else cached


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

    return _load_or_train(path, lambda p: _loaded(PostureClassifier, p),
                          lambda p, m: _save(p, m, "posture"), "posture",
                          "synthetic crops", train)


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
    """Load the cached default hand-centre model (`perception.centre_model`), or train and
    cache it (~4 min here): the tracked hands of `operators` x `frames` synthetic frames at
    each resolution and at 0, 5 and 10 mm of depth noise, against their true centres.
    """
    from perception.centre_model import CentreModel

    path = cache_dir() / model_file("centre")

    def train():
        from perception.scene import RESOLUTIONS

        model = train_centre(_synthetic_crops(RESOLUTIONS, operators, frames, 5, "hand centres"))
        model.meta["source"] = (f"synthetic, {operators} operators x {frames} frames x "
                                f"{len(RESOLUTIONS)} resolutions x noise 0, 5, 10 mm")
        return model

    return _load_or_train(path, lambda p: _loaded(CentreModel, p),
                          lambda p, m: _save(p, m, "centre"), "hand-centre", "synthetic hands", train)


def default_candidate_model(operators: int = 48, frames: int = 16):
    """Load the cached default hand-candidate ranking (`perception.candidate_model`), or
    train and cache it (~3 min here): every candidate the tracker weighs in `operators` x
    `frames` synthetic frames at each resolution and at 0, 5 and 10 mm of depth noise,
    labelled by the renderer's true hand centres.
    """
    from perception.candidate_model import CandidateModel
    from perception.scene import RESOLUTIONS

    path = cache_dir() / model_file("candidates")

    def train():
        rows: list = []
        _synthetic_crops(RESOLUTIONS, operators, frames, 7, "hand candidates", rows)
        model = train_ranker(rows)
        model.meta["source"] = (f"synthetic, {operators} operators x {frames} frames x "
                                f"{len(RESOLUTIONS)} resolutions x noise 0, 5, 10 mm")
        return model

    return _load_or_train(path, lambda p: _loaded(CandidateModel, p),
                          lambda p, m: _save(p, m, "candidate"), "hand-candidate",
                          "synthetic frames", train)


def train_ranker(rows):
    """A candidate model trained on `tracked_crops`' candidate rows (features, distance to
    the nearest true hand [m]): a hand within `candidate_model.HAND_RADIUS_M`.
    """
    from perception.candidate_model import HAND_RADIUS_M, CandidateModel

    return CandidateModel().fit(np.array([x for x, _ in rows]),
                                np.array([d for _, d in rows]) < HAND_RADIUS_M)


def train_centre(crops) -> CentreModel:
    """A centre model trained on `tracked_crops` samples (their hands and true centres)."""
    from perception.centre_model import CentreModel
    from perception.posture_features import shape_features

    return CentreModel().fit(np.array([shape_features(c.depth) for c in crops]),
                             [c.hand for c in crops], np.array([c.centre_camera for c in crops]))


def _loaded(cls, path: Path):
    """`cls.load(path)` (a model class with its own file format), or None when the file is
    missing, stale or broken (then it is trained again).
    """
    if not path.is_file():
        return None
    try:
        return cls.load(path)
    except Exception:  # noqa: BLE001 - a stale or broken cache: retrain
        return None


def default_assembly_model(operators: int = 8, repeats: int = 2):
    """Load the cached default assembly classifier (k-means + HMMs on top-view depth routes),
    or render, track and train it (~3 min here) and cache it.
    """
    from tqdm import tqdm

    from perception.assembly_depth import TopView, depth_performances
    from perception.assembly_hmm import FEATURE_VERSION, AssemblyClassifier

    view = TopView()

    def train():
        perf = []
        for o in tqdm(range(operators), desc="render + track", unit="operator", file=sys.stderr):
            perf += depth_performances(o, repeats, view, any_speed=True)
        clf = AssemblyClassifier().fit(perf)
        clf.meta = {"source": f"synthetic top view {view.resolution} at {view.fps:g} Hz, "
                              f"{operators} operators x {repeats} performances per gesture"}
        return clf

    return _cached_or_trained(
        cache_dir() / model_file("assembly"),
        "feature_version", FEATURE_VERSION, "assembly", "rendered top-view operators", train)


def default_five_state_model(operators: int = 10):
    """Load the cached default five-state classifier, or train and cache it.

    Trained, as it will run, on arm angles measured through depth: scripted right-arm
    gestures of `operators` synthetic operators, each followed by a hand-guiding arm
    (labelled idle, so that steering is not read as a gesture), rendered with ToF noise,
    tracked, and estimated by the particle filter (~1 min on 2 cores). Without the RBF
    feedback: on depth angles it scores better than with it (`gesturearm eval gestures`).
    """
    from perception.five_state import FiveStateClassifier, FiveStateConfig
    from perception.gesture_depth import depth_gesture_set, filled

    def train():
        seqs = depth_gesture_set(range(operators), n_gestures=4, steering_frames=240)
        clf = FiveStateClassifier(FiveStateConfig(feedback=False)).fit(
            [(filled(s.q_pf), s.labels) for s in seqs])
        clf.version = FIVE_STATE_VERSION
        clf.meta = {"source": f"front view 224x171, 5 mm noise, {operators} operators, "
                              "particle-filter angles, 4 gestures + steering each"}
        return clf

    path = cache_dir() / model_file("five-state")
    return _cached_or_trained(path, "version", FIVE_STATE_VERSION, "five-state gesture",
                              "rendered operators", train)


def _cached_or_trained(path: Path, version_attr: str, version: int, what: str, data: str, train):
    """The cached `what` model at `path` (of this version), or `train()`'s, then cached."""
    return _load_or_train(path, lambda p: _cached(p, version_attr, version),
                          lambda p, obj: _store(p, obj, what), what, data, train)


def _load_or_train(path: Path, load, store, what: str, data: str, train):
    """`load(path)`, or else `store(path, train())`. Processes sharing the cache train a
    model once: the first takes a lock beside the file, the others wait for it and load
    what it stored.
    """
    obj = load(path)
    if obj is None and _use_shipped():
        obj = load(SHIPPED_DIR / path.name)
    if obj is not None:
        return obj
    with _lock(path):
        obj = load(path)  # trained while we waited for the lock
        if obj is not None:
            return obj
        print(f"training the default {what} model on {data} -> {path}", file=sys.stderr)
        return store(path, train())


@contextmanager
def _lock(path: Path):
    """An exclusive lock on `path`.lock (none where the cache folder cannot be written)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        f = open(path.with_suffix(".lock"), "w")  # noqa: SIM115 - closed below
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


def _cached(path: Path, version_attr: str, version: int):
    """The model pickled at `path` if it loads and carries this version, else None."""
    import joblib

    if not path.is_file():
        return None
    try:
        obj = joblib.load(path)
    except Exception:  # noqa: BLE001 - a stale or broken cache: retrain
        return None
    return obj if getattr(obj, version_attr, None) == version else None


def _store(path: Path, obj, what: str):
    """Pickle `obj` to `path` (written aside, then renamed: a reader never sees half a file)."""
    import joblib

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        joblib.dump(obj, tmp)
        os.replace(tmp, path)
    except OSError as exc:
        print(f"could not cache the {what} model ({exc}); it will be retrained next time",
              file=sys.stderr)
    return obj
