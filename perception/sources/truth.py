"""Hand truth for a recording: where each hand is, frame by frame, to score perception on.

`NAME.hands.json` beside a recording (`NAME.npz`, or the folder `NAME/`):

    {"format": 1, "frame_id": "camera", "source": "UTD-MHAD a03 s1 t1, Kinect v1 skeleton",
     "tolerance_m": 0.1,
     "frames": [{"left": [x, y, z] or null, "right": [x, y, z] or null,
                 "spine": [x, y, z] or null}, ...]}

One entry per depth frame, in the recording's order. Positions are the hand's centre
`p_camera` in metres, in the camera frame (x right, y down, z forward); null where the
hand is not known (out of view, not tracked, not marked). `spine` (optional) is the
body's spine joint: a hand counts as raised when it is above it and as held out when
it is 25 cm or more in front of it. `tolerance_m` says how far the truth itself may be
off (a Kinect skeleton's hand joint lags fast hands and sits inside the hand). The file
may come from a skeleton (`gesturearm import utdmhad`) or be marked by hand.

A frame's entry may itself be null: the frame has no truth at all (the skeleton does not
cover it, or it was not marked). Such a frame is not judged: a hand reported in it is
neither found nor false. An entry with both hands null is judged: no hand is in view,
and any hand reported there is a false one.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import PerceptionError

FORMAT = 1
SIDES = ("left", "right")


@dataclass(frozen=True)
class HandTruth:
    """A recording's hand truth: (frames, 3) arrays, NaN where unknown."""

    left: np.ndarray
    right: np.ndarray
    spine: np.ndarray
    tolerance_m: float
    source: str
    judged: np.ndarray  # (frames,) False where the frame has no truth at all

    def __len__(self) -> int:
        return len(self.left)

    def hand(self, side: str) -> np.ndarray:
        """The (frames, 3) positions of the `side` hand [m], NaN where unknown."""
        return self.left if side == "left" else self.right


def truth_path(recording: Path) -> Path:
    """The hand-truth file of a recording (`NAME.npz` or folder `NAME`): `NAME.hands.json`."""
    recording = Path(recording)
    stem = recording.with_suffix("") if recording.suffix == ".npz" else recording
    return stem.with_name(stem.name + ".hands.json")


def write_truth(path: Path, left, right, spine=None, source: str = "", tolerance_m: float = 0.1,
                judged=None) -> None:
    """Write hand truth: per frame the left and right hand (and spine) positions [m], camera
    frame; a row of NaN (or None) is written as null, and a frame `judged` False (default:
    all judged) as a null entry.
    """
    def rows(a):
        a = a if a is not None else [None] * len(left)
        return [None if r is None or not np.all(np.isfinite(r)) else [round(float(v), 5) for v in r]
                for r in a]

    judged = [True] * len(left) if judged is None else [bool(j) for j in judged]
    frames = [{"left": lft, "right": rgt, "spine": sp} if ok else None
              for lft, rgt, sp, ok in zip(rows(left), rows(right), rows(spine), judged)]
    Path(path).write_text(json.dumps({"format": FORMAT, "frame_id": "camera", "source": source,
                                      "tolerance_m": tolerance_m, "frames": frames}))


def read_truth(path: Path) -> HandTruth:
    """Read a hand-truth file; a PerceptionError names the file and what is wrong with it."""
    path = Path(path)
    try:
        d = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise PerceptionError(f"{path}: not a readable hand-truth file ({exc})") from exc
    if not isinstance(d, dict) or d.get("format") != FORMAT or not isinstance(d.get("frames"), list):
        raise PerceptionError(f"{path}: a hand-truth file has 'format': {FORMAT} and a 'frames' list")
    if d.get("frame_id", "camera") != "camera":
        raise PerceptionError(f"{path}: hand truth must be in the camera frame, got {d.get('frame_id')!r}")
    out = {k: np.full((len(d["frames"]), 3), np.nan) for k in (*SIDES, "spine")}
    judged = np.ones(len(d["frames"]), bool)
    for i, fr in enumerate(d["frames"]):
        if fr is None:
            judged[i] = False
            continue
        if not isinstance(fr, dict):
            raise PerceptionError(f"{path}: frame {i} is neither an object nor null")
        for k, arr in out.items():
            v = fr.get(k)
            if v is None:
                continue
            if not (isinstance(v, list) and len(v) == 3 and all(isinstance(x, (int, float)) for x in v)
                    and all(math.isfinite(x) for x in v)):
                raise PerceptionError(f"{path}: frame {i} '{k}' must be [x, y, z] in metres or null, "
                                      f"got {v!r}")
            arr[i] = v
    tol = d.get("tolerance_m", 0.1)
    if not isinstance(tol, (int, float)) or not 0 < tol < 1:
        raise PerceptionError(f"{path}: 'tolerance_m' must be a number in (0, 1) m, got {tol!r}")
    return HandTruth(out["left"], out["right"], out["spine"], float(tol), str(d.get("source", "")), judged)
