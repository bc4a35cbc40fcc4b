"""Top-view perception for the assembly cell: depth frame in, HandStates + AssemblyStep out.

One object per camera: the top-view tracker, the route feature, the online
recogniser; `process(frame)` gives the two HandStates (world frame) and the
AssemblyStep of the frame, plus the recogniser's event tag ("" most frames).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridge.messages import SIDES, TRAY_SLOTS, AssemblyStep, HandState, RobotState
from perception.assembly.hmm import AssemblyClassifier
from perception.assembly.online import AssemblyRecognizer, StepEstimate
from perception.hands import TrackResult
from perception.hands.top_tracker import TopViewTracker, assembly_feature
from perception.pipeline import hand_state
from perception.sources.frame import DepthFrame

# [ns] tray sensors older than this (no RobotState since) are not known any more: a robot
# that went silent must not make every take read as empty-handed
TRAYS_STALE_NS = 1_000_000_000


@dataclass
class AssemblyOutput:
    """What one frame gave."""

    hands: list[HandState]
    step: AssemblyStep
    estimate: StepEstimate
    track: TrackResult


class AssemblyPerception:
    """Tracker + recogniser of one top-view camera."""

    def __init__(self, clf: AssemblyClassifier, heading: float, background: list | None = None):
        self.tracker = TopViewTracker()
        if background is not None:
            self.tracker.set_background(background)
        self.recognizer = AssemblyRecognizer(clf)
        self.heading = heading  # the operator's facing about world z [rad]
        self._feature = None
        self.seq = 0
        self._trays_ns: int | None = None  # stamp of the RobotState the trays came with

    def on_robot(self, msg: RobotState) -> None:
        """The newest RobotState: its arm is left out of the operator's body, its trays'
        sensors tell the recogniser whether a take took a part.
        """
        self.tracker.set_robot(np.reshape(msg.arm_points, (-1, 3)) if msg.arm_points else None)
        self.recognizer.set_trays({t: bool(v) for t, v in zip(TRAY_SLOTS, msg.tray_parts)}
                                  if msg.tray_parts else None)
        self._trays_ns = msg.stamp_ns if msg.tray_parts else None

    def process(self, frame: DepthFrame) -> AssemblyOutput:
        """Track, recognise, and build the messages of one frame."""
        if self._trays_ns is not None and frame.stamp_ns - self._trays_ns > TRAYS_STALE_NS:
            self.recognizer.set_trays(None)  # the robot went silent: takes are not checked
            self._trays_ns = None
        res = self.tracker.update(frame)
        self._feature = assembly_feature(res, self.heading, self._feature)
        est = self.recognizer.update(self._feature)
        hands = []
        for side in SIDES:  # no posture from above: the top-view hands stay "unknown"
            self.seq += 1
            hands.append(hand_state(res.hands[side], side, frame.stamp_ns, self.seq))
        self.seq += 1
        step = AssemblyStep(frame.stamp_ns, self.seq, est.gesture, est.step_index,
                            float(min(max(est.confidence, 0.0), 1.0)), float(est.progress),
                            est.event)
        return AssemblyOutput(hands, step, est, res)
