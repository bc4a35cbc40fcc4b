"""Kinect skeleton recordings (MSRC-12, UTKinect-Action3D) as joints, arm angles and routes.

Both use the Kinect SDK v1 joint order (20 joints, metres, camera frame, y up).
`skeleton_features` turns a (frames, 20, 3) array into per-frame numbers the
gesture classifiers share with the depth pipeline: the 4 angles of each arm
(`perception.gestures.arm_angles`) and each hand relative to the shoulder centre in the
torso frame, divided by the shoulder width.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import PerceptionError
from perception.gestures.arm_angles import arm_angles_batch, torso_frame, torso_frames

JOINTS = ("hip_center", "spine", "shoulder_center", "head", "shoulder_left", "elbow_left",
          "wrist_left", "hand_left", "shoulder_right", "elbow_right", "wrist_right", "hand_right",
          "hip_left", "knee_left", "ankle_left", "foot_left", "hip_right", "knee_right",
          "ankle_right", "foot_right")
J = {name: i for i, name in enumerate(JOINTS)}
MSRC12_GESTURES = {1: "lift_arms", 3: "push_right", 6: "shoot", 9: "had_enough"}
UP = np.array([0.0, 1.0, 0.0])  # Kinect camera frame


@dataclass(frozen=True)
class Segment:
    """One labelled gesture performance."""

    joints: np.ndarray  # (frames, 20, 3) [m]
    label: str
    person: str
    source: str


def skeleton_features(joints: np.ndarray, up: np.ndarray = UP) -> np.ndarray:
    """(frames, 14): left arm angles, right arm angles, left and right hand (normalised)."""
    joints = np.asarray(joints, dtype=float)
    sl, sr = joints[:, J["shoulder_left"]], joints[:, J["shoulder_right"]]
    R = torso_frames(sl, sr, up)
    width = np.maximum(np.linalg.norm(sl - sr, axis=1), 0.05)[:, None]
    centre = joints[:, J["shoulder_center"]]
    cols = [arm_angles_batch(joints[:, J[f"shoulder_{side}"]], joints[:, J[f"elbow_{side}"]],
                             joints[:, J[f"wrist_{side}"]], R, side) for side in ("left", "right")]
    for side in ("left", "right"):  # R^T (hand - centre) / width
        cols.append(np.einsum("nji,nj->ni", R, joints[:, J[f"hand_{side}"]] - centre) / width)
    return np.concatenate(cols, axis=1) if len(joints) else np.zeros((0, 14))


def body_features(joints: np.ndarray, up: np.ndarray = UP) -> np.ndarray:
    """(frames, 7) whole-body numbers: the hip centre's displacement since the first frame (in
    that frame's torso axes, over the shoulder width), the trunk's lean from vertical [rad],
    the head's height above the hips (over the shoulder width), both knee angles [rad].
    Walking, sitting down, standing up, picking up differ here, not in the arms.
    """
    f0 = joints[0]
    R0 = torso_frame(f0[J["shoulder_left"]], f0[J["shoulder_right"]], up)
    width = max(float(np.linalg.norm(f0[J["shoulder_left"]] - f0[J["shoulder_right"]])), 0.05)
    hip = joints[:, J["hip_center"]]
    rel = (hip - hip[0]) @ R0 / width
    trunk = joints[:, J["shoulder_center"]] - hip
    lean = np.arccos(np.clip(trunk @ up / np.maximum(np.linalg.norm(trunk, axis=1), 1e-6), -1, 1))
    head = (joints[:, J["head"]] - hip) @ up / width
    knees = []
    for s in ("left", "right"):
        a = joints[:, J[f"hip_{s}"]] - joints[:, J[f"knee_{s}"]]
        b = joints[:, J[f"ankle_{s}"]] - joints[:, J[f"knee_{s}"]]
        cos = np.sum(a * b, 1) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-9)
        knees.append(np.arccos(np.clip(cos, -1, 1)))
    return np.column_stack([rel, lean, head, *knees])


def skeleton_route(frame: np.ndarray, side: str, n: int = 6) -> np.ndarray:
    """The head -> hand route along the skeleton, sampled at n points (vectors from the head)."""
    chain = [J["head"], J["shoulder_center"], J[f"shoulder_{side}"], J[f"elbow_{side}"],
             J[f"wrist_{side}"], J[f"hand_{side}"]]
    p = frame[chain]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    t = s[-1] * np.arange(1, n + 1) / n
    pts = np.stack([np.interp(t, s, p[:, k]) for k in range(3)], 1)
    return pts - p[0]


# -- MSRC-12 --------------------------------------------------------------------------------
MSRC12_NAME = re.compile(r"P\d+_\d+_(\d+)A?_p(\d+)\.csv$")  # groups: gesture, person


def msrc12_action_points_us(tagstream: Path) -> list[float]:
    """The tagged action points of a MSRC-12 .tagstream, in the csv's microseconds."""
    lines = [ln for ln in Path(tagstream).read_text().splitlines()[1:] if ";" in ln]
    return [(float(ln.split(";")[0]) * 1000 + 24937.5) / 49875 for ln in lines]


def read_msrc12(folder: Path, before_s: float = 0.9, after_s: float = 0.4) -> list[Segment]:
    """One segment per performed gesture: the frames around each tagged action point."""
    folder = Path(folder)
    out = []
    for csv in sorted(folder.glob("*.csv")):
        m = MSRC12_NAME.search(csv.name)
        if not m or int(m.group(1)) not in MSRC12_GESTURES:
            continue
        try:
            data = np.loadtxt(csv, ndmin=2)  # space-separated despite the name
        except ValueError as exc:
            raise PerceptionError(f"{csv}: not a MSRC-12 csv: {exc}") from exc
        if data.shape[1] != 81:
            raise PerceptionError(f"{csv}: expected 81 columns, got {data.shape[1]}")
        t_us = data[:, 0]
        joints = data[:, 1:].reshape(-1, 20, 4)[:, :, :3]
        tags = csv.with_suffix(".tagstream")
        if not tags.exists():
            continue
        for t_ap in msrc12_action_points_us(tags):
            sel = (t_us >= t_ap - before_s * 1e6) & (t_us <= t_ap + after_s * 1e6)
            seg = joints[sel]
            seg = seg[np.abs(seg).sum(axis=(1, 2)) > 0]  # frames with a skeleton
            if len(seg) >= 10:
                out.append(Segment(seg, MSRC12_GESTURES[int(m.group(1))], m.group(2), csv.name))
    return out


# -- UTKinect --------------------------------------------------------------------------------
def read_utkinect_ranges(label_path: Path) -> dict[str, list[tuple[str, int, int]]]:
    """{sequence: [(action, first frame id, last frame id)]} of actionLabel.txt (NaN skipped)."""
    ranges: dict[str, list[tuple[str, int, int]]] = {}
    current = None
    for raw in Path(label_path).read_text().splitlines():
        line = raw.strip()
        if re.fullmatch(r"s\d+_e\d+", line):
            current = line
            ranges[current] = []
        elif current and ":" in line:
            name, rng = line.split(":", 1)
            parts = rng.split()
            if len(parts) == 2 and all(p.lstrip("-").isdigit() for p in parts):
                ranges[current].append((name.strip(), int(parts[0]), int(parts[1])))
    return ranges


def read_utkinect(folder: Path, labels_file: str = "actionLabel.txt") -> list[Segment]:
    """One segment per labelled action range of every sequence."""
    folder = Path(folder)
    ranges = read_utkinect_ranges(folder / labels_file)
    out = []
    for seq, items in ranges.items():
        path = folder / f"joints_{seq}.txt"
        if not path.exists():
            continue
        data = np.loadtxt(path, ndmin=2)
        ids = data[:, 0].astype(int)
        joints = data[:, 1:61].reshape(-1, 20, 3)
        for name, a, b in items:
            sel = (ids >= a) & (ids <= b)
            if np.count_nonzero(sel) >= 5:
                out.append(Segment(joints[sel], name, seq.split("_")[0], path.name))
    return out
