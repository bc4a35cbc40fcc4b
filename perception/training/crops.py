"""Synthetic data through the live pipeline: tracked hand crops with their true posture
and centre.

Crops come from what the tracker segments in rendered, noisy frames (not from
the renderer's masks), so a classifier trained on them sees what it will see
live. Operators are numbered; train and test use disjoint numbers.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from perception.hands import Hand, HandTracker
from perception.posture.features import hand_crop
from perception.synthetic.human import Anthropometry, Operator
from perception.synthetic.noise import TofNoise
from perception.synthetic.poses import sample_front
from perception.synthetic.scene import SceneConfig, SceneRenderer


@dataclass(frozen=True)
class CropSample:
    """One tracked hand crop; with the tracker's hand and the true centre (camera frame)."""

    depth: np.ndarray
    amplitude: np.ndarray
    posture: str
    operator: int
    hand: Hand | None = None
    centre_camera: np.ndarray | None = None  # [m]


def operator(index: int) -> Operator:
    """Operator number `index` (the same body for the same number)."""
    return Operator(Anthropometry.random(np.random.default_rng(10_000 + index)))


def tracked_crops(operators: list[int], frames_per_operator: int, resolution: str = "224x171",
                  noise: TofNoise | None = None, seed: int = 0,
                  distance: tuple[float, float] = (1.2, 2.5),
                  candidates: list | None = None) -> Iterator[CropSample]:
    """Crops of the hands the tracker finds and matches (within 6 cm) to a true hand. With
    a list `candidates`, every candidate the tracker weighed in those frames is appended to
    it: (its `candidate_model.features` row, its distance to the nearest true hand's centre
    [m]), what `model_cache.train_ranker` learns from.
    """
    noise = TofNoise() if noise is None else noise
    for op_i in operators:
        op = operator(op_i)
        rng = np.random.default_rng(seed * 1_000_003 + op_i)
        for _ in range(frames_per_operator):
            s = sample_front(rng, resolution, op, distance)
            rf = SceneRenderer(s.camera, SceneConfig(noise=noise)).render(op, s.pose, rng=rng)
            tracker = HandTracker()
            res = tracker.update(rf.frame)
            if candidates is not None:
                truth = [rf.frame.to_camera(t.centre) for t in rf.hands.values()]
                candidates += [(x, min(float(np.linalg.norm(h.p_camera - c)) for c in truth))
                               for h, x in tracker.candidate_rows()]
            for hand in res.hands.values():
                if not hand.detected:
                    continue
                p = rf.frame.to_world(hand.p_camera)
                best = min(rf.hands.values(), key=lambda t: np.linalg.norm(t.centre - p))
                if np.linalg.norm(best.centre - p) > 0.06:
                    continue
                T = rf.frame.T_world_camera
                yield CropSample(hand_crop(rf.frame.depth, *hand.pixels),
                                 hand_crop(rf.frame.amplitude, *hand.pixels), best.posture, op_i,
                                 hand, T[:3, :3].T @ (best.centre - T[:3, 3]))
