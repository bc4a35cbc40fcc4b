"""The labelled-recording folder format for gestures, and importers for the shared Kinect data.

A folder holds `labels.csv` with columns `file,start_s,end_s,label` (one row per
labelled segment; frames outside every segment are idle) and, per recording, a
skeleton CSV: a header `t_s` then `<joint>_x,<joint>_y,<joint>_z` columns in
metres, for at least head, shoulder_left, shoulder_right, elbow_left,
elbow_right, wrist_left, wrist_right, hand_left, hand_right (spine and
hip_center optional). The coordinate frame is the sensor's, y up.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import PerceptionError
from perception.skeleton.recordings import (
    JOINTS,
    MSRC12_GESTURES,
    MSRC12_NAME,
    msrc12_action_points_us,
    read_utkinect_ranges,
)

REQUIRED = ("head", "shoulder_left", "shoulder_right", "elbow_left", "elbow_right", "wrist_left",
            "wrist_right", "hand_left", "hand_right")


@dataclass
class Recording:
    """One skeleton recording with its frame labels."""

    name: str
    t_s: np.ndarray  # (n,)
    joints: np.ndarray  # (n, 20, 3) in JOINTS order (missing optional joints: shoulder centre)
    labels: np.ndarray  # (n,) str, "idle" outside segments
    person: str = ""


def write_recording(folder: Path, name: str, t_s: np.ndarray, joints: np.ndarray) -> None:
    """Write one skeleton CSV (all 20 joints)."""
    cols = ["t_s"] + [f"{j}_{a}" for j in JOINTS for a in "xyz"]
    data = np.column_stack([t_s, joints.reshape(len(joints), -1)])
    with open(folder / name, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        w.writerows(np.round(data, 5).tolist())


def read_folder(folder: Path) -> list[Recording]:
    """Every recording named in labels.csv, with per-frame labels."""
    folder = Path(folder)
    lab_path = folder / "labels.csv"
    if not lab_path.is_file():
        raise PerceptionError(f"{folder}: no labels.csv (columns file,start_s,end_s,label)")
    segs: dict[str, list[tuple[float, float, str]]] = {}
    with open(lab_path, newline="") as f:
        reader = csv.DictReader(f)
        missing = {"file", "start_s", "end_s", "label"} - set(reader.fieldnames or [])
        if missing:
            raise PerceptionError(f"{lab_path}: missing column(s) {', '.join(sorted(missing))}")
        for i, row in enumerate(reader, start=2):
            try:
                a, b = float(row["start_s"]), float(row["end_s"])
            except ValueError as exc:
                raise PerceptionError(f"{lab_path}:{i}: start_s/end_s must be numbers") from exc
            if not b > a:
                raise PerceptionError(f"{lab_path}:{i}: end_s must be after start_s")
            segs.setdefault(row["file"], []).append((a, b, row["label"].strip()))
    out = []
    for name, items in segs.items():
        path = folder / name
        if not path.is_file():
            raise PerceptionError(f"{lab_path}: names {name}, which is not in {folder}")
        out.append(_read_skeleton(path, items))
    if not out:
        raise PerceptionError(f"{lab_path}: no labelled segments")
    return out


def _read_skeleton(path: Path, segments) -> Recording:
    with open(path, newline="") as f:
        header = next(csv.reader(f), None)
    if not header or header[0] != "t_s":
        raise PerceptionError(f"{path}: the first column must be t_s")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise PerceptionError(f"{path}: not a numeric CSV: {exc}") from exc
    index = {c: i for i, c in enumerate(header)}
    missing = [j for j in REQUIRED if f"{j}_x" not in index]
    if missing:
        raise PerceptionError(f"{path}: missing joint column(s) for {', '.join(missing)}")
    n = len(data)
    joints = np.zeros((n, len(JOINTS), 3))
    for k, j in enumerate(JOINTS):
        if f"{j}_x" in index:
            joints[:, k] = data[:, [index[f"{j}_{a}"] for a in "xyz"]]
    # shoulder centre when absent: the middle of the shoulders
    sc = JOINTS.index("shoulder_center")
    if "shoulder_center_x" not in index:
        sl, sr = JOINTS.index("shoulder_left"), JOINTS.index("shoulder_right")
        joints[:, sc] = (joints[:, sl] + joints[:, sr]) / 2
    t = data[:, 0]
    labels = np.full(n, "idle", dtype=object)
    for a, b, lab in segments:
        labels[(t >= a) & (t <= b)] = lab
    person = path.stem.split("_p")[-1] if "_p" in path.stem else path.stem.split("_")[0]
    return Recording(path.name, t, joints, labels, person)


def import_msrc12(src: Path, dst: Path, before_s: float = 0.9, after_s: float = 0.4) -> int:
    """Convert the shared MSRC-12 subset into the folder format; returns the segment count."""
    src, dst = Path(src), Path(dst)
    dst.mkdir(parents=True, exist_ok=True)
    rows = []
    for path in sorted(src.glob("*.csv")):
        m = MSRC12_NAME.search(path.name)
        if not m or int(m.group(1)) not in MSRC12_GESTURES or not path.with_suffix(".tagstream").exists():
            continue
        data = np.loadtxt(path, ndmin=2)
        keep = np.abs(data[:, 1:]).sum(1) > 0
        data = data[keep]
        t_s = data[:, 0] / 1e6
        joints = data[:, 1:].reshape(-1, 20, 4)[:, :, :3]
        write_recording(dst, path.name, t_s, joints)
        for t_ap_us in msrc12_action_points_us(path.with_suffix(".tagstream")):
            t_ap = t_ap_us / 1e6
            rows.append((path.name, round(t_ap - before_s, 4), round(t_ap + after_s, 4),
                         MSRC12_GESTURES[int(m.group(1))]))
    _write_labels(dst, rows)
    return len(rows)


def import_utkinect(src: Path, dst: Path, fps: float = 30.0) -> int:
    """Convert the shared UTKinect joints and action labels into the folder format."""
    src, dst = Path(src), Path(dst)
    dst.mkdir(parents=True, exist_ok=True)
    rows = []
    for seq, items in read_utkinect_ranges(src / "actionLabel.txt").items():
        path = src / f"joints_{seq}.txt"
        if not path.exists():
            continue
        data = np.loadtxt(path, ndmin=2)
        _, first = np.unique(data[:, 0], return_index=True)
        data = data[np.sort(first)]
        name = f"{seq}.csv"
        write_recording(dst, name, data[:, 0] / fps, data[:, 1:61].reshape(-1, 20, 3))
        rows += [(name, a / fps, b / fps, lab) for lab, a, b in items]
    _write_labels(dst, rows)
    return len(rows)


def _write_labels(dst: Path, rows) -> None:
    with open(dst / "labels.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["file", "start_s", "end_s", "label"])
        w.writerows(rows)
