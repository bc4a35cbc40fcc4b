"""Dynamic arm gestures per frame: particle-filter angles -> five-state classifier -> GestureState.

The perception node's last stage for the front view. For each arm it runs
the particle-filter arm tracker on the frame (hung from the tracked head,
scored against the depth image and the tracked hand), feeds the 4 angles to
that arm's five-state classifier (the caller's model: the default is trained
without the RBF feedback), debounces the label
(majority over the last frames, with a null label that keeps the previous
state), and publishes a GestureState. When the state is pointing, the ray
runs from the estimated shoulder through the hand (the tracked hand centre,
or the filter's when the tracker lost it), world frame.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from bridge.messages import GESTURE_STATES as STATES
from bridge.messages import GestureState
from perception.gestures.arm_from_depth import pointing_ray
from perception.gestures.arm_tracker import ArmParticleFilter, ArmTrackerConfig
from perception.gestures.five_state import ClassLabelFilter, FiveStateClassifier
from perception.sources.frame import DepthFrame


@dataclass
class ArmGesturesConfig:
    """Settings of the per-arm five-state recognition on tracked depth."""
    sides: tuple[str, ...] = ("right",)
    facing_world: tuple[float, float, float] = (-1.0, 0.0, 0.0)  # the operator faces the camera
    floor_z_m: float = -0.75
    debounce_window: int = 7
    debounce_min: int = 5
    min_pointing_extension: float = 0.8  # shoulder-hand distance over the straight arm's reach:
    # a pointing arm is stretched; a bent arm labelled pointing gives no ray
    tracker: ArmTrackerConfig | None = None
    warmup_frames: int = 5  # after a (re)start the filter's particles are spread over the
    # joint ranges: its first estimates are no pose, and are not classified (idle)


@dataclass
class ArmGesture:
    """One arm in one frame."""

    side: str
    state: str  # debounced
    raw_state: str
    scores: dict[str, float]
    q: np.ndarray | None
    shoulder: np.ndarray | None
    hand: np.ndarray | None
    ray: tuple[np.ndarray, np.ndarray] | None  # (origin, unit direction) when pointing


class ArmGestures:
    """Both arms' filters and classifiers; `update` once per frame."""

    def __init__(self, model: FiveStateClassifier, config: ArmGesturesConfig | None = None):
        self.config = c = config or ArmGesturesConfig()
        self.filters = {s: ArmParticleFilter(s, c.tracker, np.array(c.facing_world), c.floor_z_m)
                        for s in c.sides}
        self.classifiers = {}
        for s in c.sides:
            clf = copy.copy(model)  # shares the trained networks, own history
            clf.reset()
            self.classifiers[s] = clf
        self.debounce = {s: ClassLabelFilter(c.debounce_window, c.debounce_min) for s in c.sides}
        self.state = {s: "idle" for s in c.sides}
        self.frames = {s: 0 for s in c.sides}  # since the filter (re)started
        self.seq = 0

    def update(self, frame: DepthFrame, head_world: np.ndarray | None,
               hands_world: dict[str, np.ndarray | None]) -> dict[str, ArmGesture]:
        """One frame: the tracked head and each side's tracked hand centre (None: not found)."""
        out = {}
        for s in self.config.sides:
            hand_obs = hands_world.get(s)
            est = self.filters[s].update(frame, head_world, hand_obs)
            if est is None:  # no body: the arm is idle as far as anyone can tell
                self.classifiers[s].reset()
                self.state[s] = "idle"
                self.frames[s] = 0
                out[s] = ArmGesture(s, "idle", "idle", {"idle": 1.0}, None, None, None, None)
                continue
            self.frames[s] += 1
            if self.frames[s] <= self.config.warmup_frames:
                out[s] = ArmGesture(s, "idle", "idle", {"idle": 1.0}, est.q, est.shoulder,
                                    est.hand, None)
                continue
            raw, scores = self.classifiers[s].update(est.q)
            lab = self.debounce[s](raw)
            if lab is not None:
                self.state[s] = lab
            hand = np.asarray(hand_obs, float) if hand_obs is not None else est.hand
            ray = None
            stretched = np.linalg.norm(hand - est.shoulder) >= \
                self.config.min_pointing_extension * est.reach
            if self.state[s] == "pointing" and stretched:
                ray = pointing_ray(est.shoulder, hand)
            out[s] = ArmGesture(s, self.state[s], raw, scores, est.q, est.shoulder, hand, ray)
        return out

    def messages(self, gestures: dict[str, ArmGesture], stamp_ns: int) -> list[GestureState]:
        """One GestureState per tracked side, stamped with the frame's capture time."""
        msgs = []
        for s, g in gestures.items():
            self.seq += 1
            scores = {k: float(np.clip(v, 0.0, 1.0)) for k, v in g.scores.items() if k in STATES}
            ray_o = tuple(float(x) for x in g.ray[0]) if g.ray else None
            ray_d = tuple(float(x) for x in g.ray[1]) if g.ray else None
            msgs.append(GestureState(stamp_ns, self.seq, s, g.state, scores, ray_o, ray_d))
        return msgs
