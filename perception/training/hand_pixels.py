"""Training data for the hand-pixel forest (`perception.hands.pixels`): the body pixels the
tracker builds its graph on, each with its probe-pair features and whether it lies within
`HAND_RADIUS_M` of a true hand's centre.

- `real_rows`: recordings with hand truth (`perception.sources.truth`, e.g. from
  `gesturearm import utdmhad`); frames with no known hand are skipped, pixels 8-14 cm from
  a true hand (the truth's own error) are left out;
- `synthetic_rows`: synthetic training operators (0..n-1; the evaluation's are 1000 on)
  at each resolution and 0, 5 and 10 mm of depth noise, labelled by the renderer.

Per frame every hand pixel of the graph is kept and `others` of the rest at random.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from perception.hands import HandTracker
from perception.hands.pixels import HAND_RADIUS_M, HandPixelModel
from perception.kernels import pixels as pk
from perception.sources.recorded import RecordedSource
from perception.sources.truth import SIDES, read_truth, truth_path

AMBIGUOUS_M = 0.14  # pixels between HAND_RADIUS_M and this from a true hand are not used


class Rows:
    """Feature rows, labels and a group per row (the subject or operator)."""

    def __init__(self):
        self.X: list[np.ndarray] = []
        self.y: list[np.ndarray] = []
        self.group: list[np.ndarray] = []

    def add_frame(self, tracker: HandTracker, frame, true: list[np.ndarray], offsets: np.ndarray,
                  rng: np.random.Generator, others: int, group: int) -> None:
        """The last tracked frame's body pixels against true hand centres (camera frame)."""
        if tracker.last_body is None or not true:
            return
        graph, depth_s, fg = tracker.last_body
        d = np.min([np.linalg.norm(graph.points - t, axis=1) for t in true], axis=0)
        hand = d < HAND_RADIUS_M
        rest = np.nonzero(d >= AMBIGUOUS_M)[0]
        sel = np.concatenate([np.nonzero(hand)[0], rng.choice(rest, min(len(rest), others), replace=False)])
        k = frame.intrinsics
        self.X.append(pk.pair_features(np.ascontiguousarray(depth_s, np.float32), fg, graph.rows[sel],
                                       graph.cols[sel], graph.points[sel, 2].astype(np.float64),
                                       offsets, float(k.fx), float(k.fy)))
        self.y.append(hand[sel])
        self.group.append(np.full(len(sel), group))

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(X, y, group) of every frame added."""
        if not self.X:
            return np.zeros((0, 0), np.float32), np.zeros(0, bool), np.zeros(0, int)
        return np.concatenate(self.X), np.concatenate(self.y), np.concatenate(self.group)


def subject_of(name: str) -> int:
    """The subject number in a name like `a03_s5_t1` (0 when it has none)."""
    for part in name.split("_"):
        if part[:1] == "s" and part[1:].isdigit():
            return int(part[1:])
    return 0


def real_rows(recordings: Iterable[Path], offsets: np.ndarray, rows: Rows, others: int = 60,
              seed: int = 0, keep: Callable[[int], bool] | None = None) -> Rows:
    """Add every frame with a known hand of each recording (`keep(subject)` False: skipped)."""
    rng = np.random.default_rng(seed)
    tracker = HandTracker()
    for path in recordings:
        subject = subject_of(Path(path).stem)
        if keep is not None and not keep(subject):
            continue
        truth = read_truth(truth_path(path))
        tracker.reset()
        for i, frame in enumerate(RecordedSource(path)):
            if i >= len(truth):
                break
            tracker.update(frame)
            true = [truth.hand(s)[i] for s in SIDES if np.all(np.isfinite(truth.hand(s)[i]))]
            rows.add_frame(tracker, frame, true, offsets, rng, others, subject)
    return rows


def synthetic_rows(operators: int, frames: int, resolutions: Iterable[str], offsets: np.ndarray,
                   rows: Rows, others: int = 60, seed: int = 11, progress=None) -> Rows:
    """Add `frames` random front-view frames of each training operator per resolution and
    noise level (group: -1 - operator).
    """
    from perception.synthetic.noise import TofNoise
    from perception.synthetic.poses import sample_front
    from perception.synthetic.scene import SceneConfig, SceneRenderer
    from perception.training.crops import operator

    runs = [(res, mm) for res in resolutions for mm in (0.0, 5.0, 10.0)]
    tracker = HandTracker()
    for res, mm in (progress(runs) if progress else runs):
        for op_i in range(operators):
            op = operator(op_i)
            rng = np.random.default_rng(seed * 1_000_003 + op_i + int(mm) * 7919)
            for _ in range(frames):
                s = sample_front(rng, res, op, (1.0, 3.5))
                scene = SceneRenderer(s.camera, SceneConfig(noise=TofNoise.at_mm(mm)))
                rf = scene.render(op, s.pose, rng=rng)
                tracker.reset()
                tracker.update(rf.frame)
                true = [rf.frame.to_camera(t.centre) for t in rf.hands.values()]
                rows.add_frame(tracker, rf.frame, true, offsets, rng, others, -1 - op_i)
    return rows


def train_hand_pixels(model: HandPixelModel, rows: Rows, max_rows: int = 1_000_000) -> HandPixelModel:
    """`model` fitted on (at most `max_rows` of) `rows`, made with its `offsets_`."""
    X, y, group = rows.arrays()
    if len(y) > max_rows:
        j = np.random.default_rng(model.seed).choice(len(y), max_rows, replace=False)
        X, y, group = X[j], y[j], group[j]
    model.fit(X, y)
    model.meta.update(real_pixels=int((group >= 0).sum()), synthetic_pixels=int((group < 0).sum()),
                      subjects=sorted(int(g) for g in np.unique(group[group >= 0])),
                      synthetic_operators=int(len(np.unique(group[group < 0]))))
    return model
