"""Scripted motor-hose assembly gestures (the assembly seed) at the skeleton level.

The operator stands at the assembly table; between gestures both hands rest
in front of the body over the table ("work pose"). The five gestures:
G1 take a component in the right claw (the right arm reaches to the right
handover spot and comes back), G2 the same with the left, G3 join (both hands
meet at the midline), G4 screw (the right forearm turns to and fro while the
hands stay joined), G5 put the assembled hose in the box (both arms reach
forward-left and come back). Operators vary in height, speed (+-40 %),
amplitude and noise. Joints come from the body model (`perception.synthetic.human`).
"""

from __future__ import annotations

import numpy as np

from bridge.messages import ASSEMBLY_STEPS, ASSEMBLY_TASK
from perception.skeleton.recordings import skeleton_route
from perception.synthetic.gesture_motion import _segment
from perception.synthetic.human import Anthropometry, ArmPose, BodyPose, Operator

GESTURES = ASSEMBLY_STEPS
TASK = ASSEMBLY_TASK
WORK = np.array([0.55, 0.15, 0.0, 1.35])  # both arms: hands over the table in front


def _key_poses(g: str, rng: np.random.Generator, amp: float):
    """(left keyframes, right keyframes) of gesture g (the first and last are the work pose)."""
    w = WORK + rng.normal(0, 0.03, 4)
    reach = lambda q1, q2, q4: np.array([q1 * amp, q2 * amp, 0.0, q4])  # noqa: E731
    if g == "G1":
        return [w, w, w], [w, reach(1.0, 0.6, 0.35), w]
    if g == "G2":
        return [w, reach(1.0, 0.6, 0.35), w], [w, w, w]
    if g == "G3":
        j = w + np.array([0.15, -0.25, -0.3, 0.25])
        return [w, j, w], [w, j, w]
    if g == "G4":
        j = w + np.array([0.15, -0.25, -0.3, 0.25])
        return [w, j, j, w], [w, j, "screw", w]
    box = reach(1.25, 0.2, 0.2)
    return [w, box + np.array([0, 0.3, 0, 0]), w], [w, box + np.array([0, -0.35, 0, 0]), w]


def gesture_angles(g: str, rng: np.random.Generator, speed: float, amp: float, fps: float = 30.0):
    """(left (n, 4), right (n, 4)) angle trajectories of one performance."""
    left_k, right_k = _key_poses(g, rng, amp)
    n_seg = len(left_k) - 1
    durs = [max(6, int(rng.uniform(0.5, 0.9) / speed * fps)) for _ in range(n_seg)]
    out = []
    for keys in (left_k, right_k):
        parts, prev = [], keys[0]
        for i in range(n_seg):
            nxt = keys[i + 1]
            if isinstance(nxt, str):  # screwing: turn the forearm to and fro
                t = np.arange(durs[i] * 2) / fps
                q = np.repeat(prev[None], len(t), 0)
                q[:, 2] += 0.5 * amp * np.sin(2 * np.pi * 1.8 * speed * t)
                parts.append(q)
                continue
            parts.append(_segment(prev, nxt, durs[i]))
            prev = nxt
        out.append(np.vstack(parts))
    m = max(len(out[0]), len(out[1]))
    # pad the shorter arm with its last pose so both have the same length
    out = [np.vstack([o, np.repeat(o[-1:], m - len(o), 0)]) for o in out]
    return out[0], out[1]


def route_features(op: Operator, left: np.ndarray, right: np.ndarray, noise_m: float,
                   rng: np.random.Generator) -> np.ndarray:
    """(n, 36): the two head->hand routes (6 points each) in the torso frame, / height."""
    H = op.body.height
    feats = np.zeros((len(left), 36))
    for i, (ql, qr) in enumerate(zip(left, right)):
        pose = BodyPose(np.zeros(3), 0.0, 0.0, ArmPose(ql), ArmPose(qr))
        _, t, _ = op.primitives(pose)
        joints = np.zeros((20, 3))
        # the skeleton chain the route follows: head, shoulder centre, shoulder, elbow, wrist, hand
        head = np.array([0.005 * H, 0, 0.935 * H])
        joints[3], joints[2] = head, (t["left"].shoulder + t["right"].shoulder) / 2
        for side, base in (("left", 4), ("right", 8)):
            joints[base:base + 4] = [t[side].shoulder, t[side].elbow, t[side].wrist, t[side].centre]
        f = np.concatenate([skeleton_route(joints, "left").ravel(), skeleton_route(joints, "right").ravel()])
        feats[i] = f / H
    return feats + rng.normal(0, noise_m, feats.shape)


def operator_performances(operator: int, repeats: int = 4, noise_m: float = 0.005):
    """[(gesture, features (n, 36))] of one operator, `repeats` performances per gesture."""
    rng = np.random.default_rng(90_000 + operator)
    op = Operator(Anthropometry.random(rng))
    speed, amp = float(rng.uniform(0.6, 1.4)), float(rng.uniform(0.85, 1.15))
    out = []
    for _ in range(repeats):
        for g in GESTURES:
            left, right = gesture_angles(g, rng, speed * rng.uniform(0.9, 1.1), amp)
            out.append((g, route_features(op, left, right, noise_m, rng)))
    return out
