"""The whole per-frame perception: track the hands, classify their posture, publishable output.

`Perception.process(frame)` returns a `FrameResult` with the two hands (world
frame), each with centre, orientation, posture and confidences, the head->hand
routes (the assembly seed's 36-number feature) and the time of every stage.
`to_hand_states` turns it into bridge HandStates; `dump_line` into the JSON
line of `gesturearm perception --dump`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from bridge.messages import SIDES, HandState
from perception.hands import Hand, HandTracker, TrackerConfig, apply_surface_bias
from perception.hands.candidates import CandidateModel
from perception.hands.centre import CentreModel
from perception.hands.pixels import HandPixelModel
from perception.posture.classifier import PostureClassifier
from perception.posture.features import amplitude_pixel_features, hand_crop, pixel_features
from perception.sources.frame import DepthFrame


@dataclass
class FrameResult:
    """What one frame gave."""

    stamp_ns: int
    hands: dict[str, Hand]
    head_world: np.ndarray | None
    stage_ms: dict[str, float] = field(default_factory=dict)

    def route_feature(self) -> np.ndarray:
        """The 36-number feature: 6 points on each head->hand route (left, right), world frame,
        as vectors from the head [m]; a hand not seen gives zeros.
        """
        return np.concatenate([self.hands[s].route.ravel() if self.hands[s].detected
                               else np.zeros(18) for s in SIDES])


class Perception:
    """Tracker + posture classifier + centre model; keeps the tracker's state between frames.

    Without a centre model the hand's centre is its surface centroid pushed back by the
    constant rule (`tracker.apply_surface_bias`, by the reported posture). `ranker` (a
    `candidate_model.CandidateModel`) picks the tracker's hands among its candidates;
    without one, `hand_search.choose`'s rules do. `pixels` (a `HandPixelModel`) vetoes
    candidates whose pixels it does not take for hand (a foot, a knee).
    """

    def __init__(self, posture: PostureClassifier | None = None,
                 config: TrackerConfig | None = None, centre: CentreModel | None = None,
                 ranker: CandidateModel | None = None, pixels: HandPixelModel | None = None):
        self.tracker = HandTracker(config, ranker, pixels)
        self.posture = posture
        self.centre = centre
        self.seq = 0
        self.posture_hold_frames = 2  # a new label must be seen this often before it is reported
        self._label: dict[str, tuple[str, float, int]] = {}  # side -> (label, conf, streak)

    def reset(self) -> None:
        """Forget everything carried between frames: the previous hands and the debounced
        palm/fist labels (a new sequence, or frames that are not one).
        """
        self.tracker.reset()
        self._label = {}

    def process(self, frame: DepthFrame) -> FrameResult:
        """Track and classify one frame."""
        t0 = time.perf_counter()
        tr = self.tracker.update(frame)
        t1 = time.perf_counter()
        image = frame.depth
        for hand in tr.hands.values():
            if not hand.detected:
                continue
            shape_svm = self.posture is not None and self.posture.method == "shape_svm"
            x = (pixel_features(image, *hand.pixels) if shape_svm or self.centre is not None
                 else None)
            if self.posture is not None:
                if shape_svm:
                    xa = (amplitude_pixel_features(frame.amplitude, *hand.pixels)
                          if frame.amplitude is not None and self.posture.uses_amplitude else None)
                    label, conf = self.posture.predict_features(x, xa)
                else:
                    src = frame.amplitude if frame.amplitude is not None else image
                    label, conf = self.posture.predict(hand_crop(src, *hand.pixels))
                hand.posture, hand.posture_confidence = self._debounce(hand.side, label, conf)
            if self.centre is not None:
                self.centre.place(hand, x)
            else:
                apply_surface_bias(hand, hand.posture, self.tracker.config.palm_bias_m)
            hand.p_world = frame.to_world(hand.p_camera)
        for side, hand in tr.hands.items():
            if not hand.detected:
                self._label.pop(side, None)
        t2 = time.perf_counter()
        ms = dict(tr.stage_ms)
        ms["posture"] = (t2 - t1) * 1e3
        ms["total"] = (t2 - t0) * 1e3
        return FrameResult(frame.stamp_ns, tr.hands, tr.head_world, ms)

    def _debounce(self, side: str, label: str, conf: float) -> tuple[str, float]:
        """Report a change of palm/fist only once it has held for `posture_hold_frames`."""
        cur = self._label.get(side)
        if cur is None or cur[0] == label:
            self._label[side] = (label, conf, 0)
            return label, conf
        streak = cur[2] + 1
        if streak >= self.posture_hold_frames:
            self._label[side] = (label, conf, 0)
            return label, conf
        self._label[side] = (cur[0], cur[1], streak)
        return cur[0], min(cur[1], 1.0 - conf + 0.5)

    def to_hand_states(self, res: FrameResult, frame_id: str = "world") -> list[HandState]:
        """One HandState per side (detected or not), stamped with the capture time."""
        out = []
        for side in SIDES:
            self.seq += 1
            out.append(hand_state(res.hands[side], side, res.stamp_ns, self.seq, frame_id))
        return out


def hand_state(h: Hand, side: str, stamp_ns: int, seq: int, frame_id: str = "world") -> HandState:
    """The HandState of one tracked hand (world pose, posture, confidences)."""
    if not h.detected:
        return HandState(stamp_ns, seq, side, False, frame_id=frame_id)
    return HandState(stamp_ns, seq, side, True, tuple(float(v) for v in h.p_world),
                     HandTracker.quat_xyzw(h.R_world), h.posture, float(h.posture_confidence),
                     float(h.confidence), frame_id)


def dump_line(index: int, res: FrameResult, frame: DepthFrame) -> dict:
    """The `--dump` JSON line of one frame (camera frame: x right, y down, z forward)."""
    hands = []
    for side in SIDES:
        h = res.hands[side]
        entry = {"side": side, "detected": bool(h.detected)}
        if h.detected:
            entry.update(p_camera=[round(float(v), 5) for v in h.p_camera],
                         p_world=[round(float(v), 5) for v in h.p_world],
                         q_world=[round(v, 6) for v in HandTracker.quat_xyzw(h.R_world)],
                         posture=h.posture, confidence=round(float(h.posture_confidence), 4))
        hands.append(entry)
    return {"frame": index, "stamp_ns": int(frame.stamp_ns), "hands": hands}
