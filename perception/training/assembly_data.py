"""Assembly gestures seen by the top-view depth camera, through the real tracker.

The scripted gestures of `assembly_motion` are rendered (ray-cast operator,
table, ToF noise) by the top camera over the assembly table and tracked by
`TopViewTracker`; the 36-number route features reach the classifier with the
tracker's errors in them, as they would live. Kinect-class 320x240 at 15 Hz
by default (the seed used a Kinect; at 224x171 an edge-on hand seen from
2 m is two pixels wide).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.hands.top_tracker import TopViewTracker, assembly_feature
from perception.synthetic.assembly_motion import GESTURES, WORK, gesture_angles
from perception.synthetic.human import Anthropometry, ArmPose, BodyPose, Operator
from perception.synthetic.noise import TofNoise
from perception.synthetic.scene import FLOOR_Z, Camera, SceneConfig, SceneRenderer

OPERATOR_X = 1.30  # [m] world x of the operator's feet, facing the robot (-x)
TABLE_X = (0.3, 0.95)  # [m] the assembly table, between the robot and the operator
HEADING = np.pi


@dataclass(frozen=True)
class TopView:
    """The top camera and its frame rate."""

    resolution: str = "320x240"
    fps: float = 15.0
    operator_x: float = OPERATOR_X
    noise_mm: float = 5.0  # depth noise at 1 m

    def renderer(self) -> SceneRenderer:
        """The top-view scene renderer of this view."""
        cam = Camera.top(self.resolution, operator_x=self.operator_x)
        return SceneRenderer(cam, SceneConfig(table_x=TABLE_X,
                                             noise=TofNoise(sigma_1m=self.noise_mm / 1000.0)))


class TopViewFeatures:
    """Renders poses and turns each frame into the route feature (keeps tracker state)."""

    def __init__(self, view: TopView = TopView(), seed: int = 0):
        self.view = view
        self.renderer = view.renderer()
        self.rng = np.random.default_rng(seed)
        self.tracker = TopViewTracker()
        self.tracker.set_background(self.renderer.render_background(5, self.rng))
        self._prev: np.ndarray | None = None

    def reset(self) -> None:
        """Start a new performance: the tracker forgets the previous hands."""
        self.tracker.reset()
        self._prev = None

    def frame(self, op: Operator, pose: BodyPose, stamp_ns: int = 0):
        """(feature (36,), rendered frame, track result) of one pose."""
        rf = self.renderer.render(op, pose, stamp_ns, self.rng)
        res = self.tracker.update(rf.frame)
        self._prev = assembly_feature(res, HEADING, self._prev)
        return self._prev.copy(), rf, res


@dataclass(frozen=True)
class OperatorStyle:
    """One synthetic assembly operator."""

    body: Anthropometry
    speed: float  # 1 = nominal; 0.6-1.4 (+-40 %)
    amp: float
    position: np.ndarray  # feet, world [m]
    heading: float  # [rad]

    @classmethod
    def random(cls, operator: int, operator_x: float = OPERATOR_X) -> OperatorStyle:
        """The style (body, speed, amplitude) of synthetic operator `operator`."""
        rng = np.random.default_rng(90_000 + operator)
        return cls(Anthropometry.random(rng), float(rng.uniform(0.6, 1.4)),
                   float(rng.uniform(0.85, 1.15)),
                   np.array([operator_x + rng.uniform(-0.03, 0.03), rng.uniform(-0.05, 0.05), FLOOR_Z]),
                   HEADING + float(rng.uniform(-0.08, 0.08)))

    def pose(self, left: np.ndarray, right: np.ndarray) -> BodyPose:
        """The body pose for these left and right arm angles [rad]."""
        return BodyPose(self.position, self.heading, 0.0, ArmPose(left), ArmPose(right))


def rest_angles(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(left, right) (n, 4): the work pose with small hand motions (no gesture)."""
    t = np.arange(n)[:, None]
    drift = 0.04 * np.sin(2 * np.pi * t / max(n, 1) * rng.uniform(0.5, 1.5, 4) + rng.uniform(0, 6, 4))
    return (np.repeat(WORK[None], n, 0) + drift,
            np.repeat(WORK[None], n, 0) + drift[:, ::-1] * np.array([1, -1, 1, 1]))


def depth_performances(operator: int, repeats: int = 2, view: TopView = TopView(),
                       rest: bool = True, features: TopViewFeatures | None = None,
                       any_speed: bool = False) -> list[tuple[str, np.ndarray]]:
    """[(label, features (n, 36))] of one operator: `repeats` performances of every gesture,
    each tracked from depth, plus (with `rest`) as many no-gesture stretches labelled "none".
    `any_speed` draws every performance's speed from the whole 0.6-1.4 range (training:
    a few operators then cover the speeds of many).
    """
    style = OperatorStyle.random(operator, view.operator_x)
    rng = np.random.default_rng(70_000 + operator)
    op = Operator(style.body)
    feats = features or TopViewFeatures(view, seed=operator)
    out = []
    for _ in range(repeats):
        for g in (*GESTURES, "none") if rest else GESTURES:
            if g == "none":
                left, right = rest_angles(int(view.fps * rng.uniform(0.8, 1.6)), rng)
            else:
                speed = rng.uniform(0.6, 1.4) if any_speed else style.speed * rng.uniform(0.9, 1.1)
                left, right = gesture_angles(g, rng, speed, style.amp, fps=view.fps)
            feats.reset()
            out.append((g, np.array([feats.frame(op, style.pose(ql, qr))[0]
                                     for ql, qr in zip(left, right)])))
    return out


def task_stream(operator: int, cycles: int = 1, view: TopView = TopView(),
                rng: np.random.Generator | None = None):
    """Frames of an operator doing the whole task `cycles` times, resting 0.5-1.5 s before
    every gesture: yields (style, label, step index, left (4,), right (4,)).
    """
    from perception.synthetic.assembly_motion import TASK

    style = OperatorStyle.random(operator, view.operator_x)
    rng = rng or np.random.default_rng(50_000 + operator)
    for _ in range(cycles):
        for k, g in enumerate(TASK):
            for ql, qr in zip(*rest_angles(int(view.fps * rng.uniform(0.5, 1.5)), rng)):
                yield style, "none", k, ql, qr
            for ql, qr in zip(*gesture_angles(g, rng, style.speed * rng.uniform(0.9, 1.1),
                                              style.amp, fps=view.fps)):
                yield style, g, k, ql, qr
    for ql, qr in zip(*rest_angles(int(2 * view.fps), rng)):  # the last gesture's end is seen
        yield style, "none", 0, ql, qr
