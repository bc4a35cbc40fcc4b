"""The default posture model: trained on synthetic crops on first use, then cached.

The cache lives in `$GESTUREARM_CACHE` (default `~/.cache/gesturearm`), one file
per model format, so an upgrade retrains instead of loading an old pickle.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from perception.datasets import tracked_crops
from perception.posture import MODEL_FORMAT, PostureClassifier


def cache_dir() -> Path:
    """Where trained default models are kept."""
    return Path(os.environ.get("GESTUREARM_CACHE", Path.home() / ".cache" / "gesturearm"))


def default_posture_model(operators: int = 8, frames: int = 30) -> PostureClassifier:
    """Load the cached default `shape_svm` model, or train and cache it (~10 s)."""
    path = cache_dir() / f"posture_shape_svm_v{MODEL_FORMAT}.joblib"
    if path.is_file():
        try:
            return PostureClassifier.load(path)
        except Exception:  # noqa: BLE001 - a stale or broken cache: retrain
            pass
    print(f"training the default posture model on synthetic crops -> {path}", file=sys.stderr)
    crops = []
    for res in ("224x171", "320x240"):
        crops += list(tracked_crops(list(range(operators)), frames, res, seed=3))
    clf = PostureClassifier("shape_svm").fit([c.depth for c in crops], [c.posture for c in crops])
    clf.meta["source"] = f"synthetic, {operators} operators x {frames} frames x 2 resolutions"
    try:
        clf.save(path)
    except OSError as exc:
        print(f"could not cache the posture model ({exc}); it will be retrained next time",
              file=sys.stderr)
    return clf
