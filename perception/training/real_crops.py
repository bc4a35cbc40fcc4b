"""Posture folders from a user's own recordings: the hands the default perception tracks,
cut out as the crops `train posture` reads.

A palm/fist model trained on rendered hands does not carry over to every camera (a Kinect
v1 hand at 3 m is 8-10 px across, docs/recordings.md), so the way to a working posture
model is crops of one's own hands from one's own camera: record the open palm, then the
fist, and export each recording under its label. The files are named
`PERSON_RECORDING_FRAME_SIDE.png` so that `train posture` keeps each person out of the
folds it is scored on. With hand truth beside a recording (`NAME.hands.json`), only the
tracked hands within 10 cm of a true hand are written.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from perception.errors import PerceptionError
from perception.posture.classifier import CLASSES
from perception.posture.features import hand_crop
from perception.sources.recorded import RecordedSource
from perception.sources.truth import SIDES, read_truth, truth_path

NEAR_TRUTH_M = 0.10


def export_crops(recordings: list[Path], perception, out: Path, label: str, person: str,
                 kind: str = "depth", progress=None) -> dict[str, int]:
    """Write the tracked hands of every recording into `out/label/` (16-bit PNG: depth in
    mm, or the amplitude scaled to the 16-bit range); returns crops written per recording.
    """
    if label not in CLASSES:
        raise PerceptionError(f"the label must be one of {', '.join(CLASSES)}, got {label!r}")
    if not person or any(c in person for c in "_- /\\"):
        raise PerceptionError(f"--person names who is in the recordings, without _, -, / or spaces "
                              f"(it starts each file name), got {person!r}")
    folder = Path(out) / label
    folder.mkdir(parents=True, exist_ok=True)
    written: dict[str, int] = {}
    for rec in (progress(recordings) if progress else recordings):
        path = Path(rec)
        truth = read_truth(truth_path(path)) if truth_path(path).is_file() else None
        perception.reset()
        n = 0
        for i, frame in enumerate(RecordedSource(path)):
            res = perception.process(frame)
            if kind == "amplitude" and frame.amplitude is None:
                raise PerceptionError(f"{path}: has no amplitude image to export (--kind amplitude)")
            image = frame.depth if kind == "depth" else frame.amplitude
            for side, hand in res.hands.items():
                if not hand.detected or (truth is not None and not _near_truth(truth, i, hand.p_camera)):
                    continue
                crop = hand_crop(np.nan_to_num(image, nan=0.0), *hand.pixels)
                scale = 1000.0 if kind == "depth" else 60000.0 / max(float(crop.max()), 1e-9)
                name = f"{person}_{path.stem.replace('_', '')}_{i:05d}_{side}.png"
                if not cv2.imwrite(str(folder / name), np.clip(crop * scale, 0, 65535).astype(np.uint16)):
                    raise PerceptionError(f"could not write {folder / name}")
                n += 1
        written[path.stem] = n
    return written


def _near_truth(truth, i: int, p: np.ndarray) -> bool:
    if i >= len(truth) or not truth.judged[i]:
        return False
    true = [truth.hand(s)[i] for s in SIDES if np.all(np.isfinite(truth.hand(s)[i]))]
    return any(float(np.linalg.norm(p - t)) <= NEAR_TRUTH_M for t in true)
