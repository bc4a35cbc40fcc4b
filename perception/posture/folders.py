"""Posture datasets as folders: one subfolder per class (`palm/`, `fist/`) of image files.

Images may be PNG or JPEG, 8- or 16-bit, greyscale or colour (colour is turned
to grey); a 16-bit image is taken as depth. Unreadable files are skipped and
reported, never fatal; a missing class folder is an error.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from perception.errors import PerceptionError
from perception.posture.classifier import CLASSES

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"}


def load_posture_folder(root: Path) -> tuple[list[np.ndarray], list[str], list[str]]:
    """(crops, labels, skipped-file messages) of a class-per-subfolder dataset."""
    crops, labels, skipped, _ = load_posture_folder_named(root)
    return crops, labels, skipped


def load_posture_folder_named(root: Path) -> tuple[list[np.ndarray], list[str], list[str], list[str]]:
    """`load_posture_folder` and each crop's file name."""
    root = Path(root)
    if not root.is_dir():
        raise PerceptionError(f"no dataset folder at {root}")
    missing = [c for c in CLASSES if not (root / c).is_dir()]
    if missing:
        raise PerceptionError(f"{root}: needs one subfolder per class ({', '.join(CLASSES)}); "
                              f"missing {', '.join(missing)}")
    crops, labels, skipped, names = [], [], [], []
    for label in CLASSES:
        for path in sorted((root / label).iterdir()):
            if path.suffix.lower() not in IMAGE_SUFFIXES:
                continue
            img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            if img is None or img.size == 0:
                skipped.append(f"{path}: not a readable image")
                continue
            if img.ndim == 3:
                img = cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2GRAY)
            crops.append(img.astype(np.float32))
            labels.append(label)
            names.append(path.name)
    if not crops:
        raise PerceptionError(f"{root}: no readable images in {', '.join(CLASSES)}")
    return crops, labels, skipped, names


def write_posture_folder(root: Path, samples, kind: str = "depth") -> dict[str, int]:
    """Write crops as 16-bit PNGs (depth in mm, or amplitude scaled) into root/<class>/."""
    root = Path(root)
    counts = dict.fromkeys(CLASSES, 0)
    for c in CLASSES:
        (root / c).mkdir(parents=True, exist_ok=True)
    for i, s in enumerate(samples):
        img = s.depth if kind == "depth" else s.amplitude
        if kind == "depth":
            out = np.clip(img * 1000.0, 0, 65535).astype(np.uint16)
        else:
            scale = 60000.0 / max(float(img.max()), 1e-9)
            out = np.clip(img * scale, 0, 65535).astype(np.uint16)
        cv2.imwrite(str(root / s.posture / f"op{s.operator}_{i:05d}.png"), out)  # person first
        counts[s.posture] += 1
    return counts
