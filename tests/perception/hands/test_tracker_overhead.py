"""A hand raised above the head: the tracker must not take it for the head.

The head is the body's top near its lateral middle, and a hand held over the head is
higher still; the tracker takes the head's top on the part of a central column (head,
neck, torso) joined to the torso. Truth: the renderer's head sphere and hand centre.
"""

from __future__ import annotations

import numpy as np

from perception.pipeline import Perception
from perception.synthetic.human import ArmPose, BodyPose
from perception.synthetic.noise import TofNoise
from perception.synthetic.scene import FLOOR_Z, Camera, SceneConfig, SceneRenderer
from perception.training.crops import operator


def _overhead_scenes(n: int, seed: int = 0):
    """Front views, 1.4-2.2 m, the right hand raised above the head's centre line."""
    rng = np.random.default_rng(seed)
    k = 0
    while n:
        op = operator(4000 + k)
        x = 0.25 + 1.4 + 0.8 * rng.random()
        cam = Camera.front("224x171", operator_x=x, height=1.3, look_at_z=1.15)
        q = np.array([rng.uniform(2.0, 2.3), rng.uniform(0.0, 0.5), rng.uniform(-0.3, 0.3),
                      rng.uniform(1.2, 1.9)])
        pose = BodyPose(np.array([x, 0.0, FLOOR_Z]), np.pi + rng.uniform(-0.3, 0.3), 0.0,
                        ArmPose(np.array([0.2, 0.3, 0.0, 0.5]), 0.0, "fist"),
                        ArmPose(q, 0.0, "palm" if k % 2 else "fist"))
        k += 1
        prims, truths, labels = op.primitives(pose)
        head = prims[labels.index("head")]
        if truths["right"].centre[2] < head.c[2] + 0.5 * head.r:
            continue
        rf = SceneRenderer(cam, SceneConfig(noise=TofNoise())).render(op, pose, rng=rng)
        if rf.in_view("right"):
            n -= 1
            yield head, rf


def test_a_hand_over_the_head_is_found_and_the_head_stays_on_the_head():
    head_ok, found = [], []
    for head, rf in _overhead_scenes(30):
        res = Perception().process(rf.frame)
        head_ok.append(res.head_world is not None
                       and np.linalg.norm(res.head_world - head.c) < 0.15)
        d = [np.linalg.norm(h.p_world - rf.hands["right"].centre)
             for h in res.hands.values() if h.detected]
        found.append(bool(d) and min(d) < 0.10)
    # before the column test: head 65 and hand 43 of 70 such frames; after: 69 and 57
    assert np.mean(head_ok) >= 0.95
    assert np.mean(found) >= 0.72
