"""Scripted arm gestures rendered through the depth pipeline: the arm angles as perception sees them.

`depth_gesture_sequence(operator)` takes one operator's scripted right-arm
gestures (`gesture_motion`), poses the synthetic body with them in front of
the front ToF camera, renders each frame with ToF noise, tracks it
(`HandTracker`) and runs the particle-filter arm tracker on it. The result
holds, per frame, the true angles and labels, the particle filter's angles,
the analytic angles (`arm_from_depth`, NaN where the hand was not found) and
their cost, so classifiers are trained and scored on what the pipeline
measures, not on the ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.gestures.arm_from_depth import arm_from_depth
from perception.gestures.arm_tracker import ArmParticleFilter, ArmTrackerConfig
from perception.gestures.body_orientation import BodyOrientationHMM
from perception.hands import HandTracker
from perception.synthetic.gesture_motion import REST, GestureStyle, gesture_sequence, steering_sequence
from perception.synthetic.human import Anthropometry, ArmPose, BodyPose, Operator
from perception.synthetic.noise import TofNoise
from perception.synthetic.poses import face_pronation
from perception.synthetic.scene import FLOOR_Z, Camera, SceneConfig, SceneRenderer
from perception.synthetic.scripts import OPERATOR_X

FACING = np.array([-1.0, 0.0, 0.0])  # the operator faces the camera (world -x)


@dataclass
class DepthGestures:
    """One operator's rendered gesture sequence (n frames, 30 Hz)."""

    q_true: np.ndarray  # (n, 4) [rad]
    labels: np.ndarray  # (n,) indices into gesture_motion.STATES
    q_pf: np.ndarray  # (n, 4) particle filter; NaN where no head was seen
    q_analytic: np.ndarray  # (n, 4) NaN where the hand was not found
    pf_ms: np.ndarray  # (n,) particle filter time per frame
    analytic_ms: np.ndarray  # (n,) analytic arm time per frame (NaN where the hand was lost)
    detected: np.ndarray  # (n,) the tracker found the right hand
    q_pf_hmm: np.ndarray | None = None  # (n, 4) particle filter on the orientation HMM's body
    heading_err_deg: np.ndarray | None = None  # (n,) |HMM heading - true heading| (NaN: no head)


def depth_gesture_sequence(operator: int, n_gestures: int = 4, resolution: str = "224x171",
                           noise_mm: float = 5.0, pf: ArmTrackerConfig | None = None,
                           steering_frames: int = 0, turn_deg: float = 0.0) -> DepthGestures:
    """Render, track and estimate one operator's right-arm gestures (seeded by `operator`),
    then `steering_frames` of a hand-guiding arm (labelled idle: not a gesture). With
    `turn_deg` the operator turns to and fro by up to that much (a 6 s period) while
    gesturing. Two particle filters run on the same frames: one with the body facing the
    camera (`q_pf`), one on the orientation HMM's heading (`q_pf_hmm`).
    """
    import time

    rng = np.random.default_rng(90_000 + operator)
    body = Operator(Anthropometry.random(rng))
    style = GestureStyle.random(rng, noise_deg=0.0)  # the noise is the sensor's, not the angles'
    q, labels = gesture_sequence(rng, style, n_gestures=n_gestures)
    if steering_frames:
        q_s = steering_sequence(rng, style, steering_frames)
        q = np.vstack([q, q_s])
        labels = np.concatenate([labels, np.zeros(len(q_s), int)])
    cam = Camera.front(resolution, operator_x=OPERATOR_X)
    noise = TofNoise.at_mm(noise_mm)
    ren = SceneRenderer(cam, SceneConfig(noise=noise))
    tracker = HandTracker()
    pf = pf or ArmTrackerConfig(seed=operator)
    filt = ArmParticleFilter("right", pf, FACING, FLOOR_Z)
    hmm = BodyOrientationHMM(FACING, FLOOR_Z)
    filt_hmm = ArmParticleFilter("right", pf, FACING, FLOOR_Z, hmm)
    n = len(q)
    q_pf = np.full((n, 4), np.nan)
    q_an = np.full((n, 4), np.nan)
    q_hmm = np.full((n, 4), np.nan)
    head_err = np.full(n, np.nan)
    ms = np.zeros(n)
    an_ms = np.full(n, np.nan)
    det = np.zeros(n, bool)
    rest = ArmPose(REST.copy())  # the left arm hangs
    for k in range(n):
        turn = np.radians(turn_deg) * np.sin(2 * np.pi * k / (6.0 * 30.0))
        pose = BodyPose(np.array([OPERATOR_X, 0.0, FLOOR_Z]), np.pi + turn, 0.0, rest, ArmPose(q[k]))
        pose.right.pronation = face_pronation(body, pose, "right", cam.T_world_camera[:3, 3])
        rf = ren.render(body, pose, rng=rng)
        res = tracker.update(rf.frame)
        hand = res.hands["right"]
        det[k] = hand.detected
        t0 = time.perf_counter()
        est = filt.update(rf.frame, res.head_world, hand.p_world if hand.detected else None)
        ms[k] = (time.perf_counter() - t0) * 1e3
        if est is not None:
            q_pf[k] = est.q
        est = filt_hmm.update(rf.frame, res.head_world, hand.p_world if hand.detected else None)
        if est is not None:
            q_hmm[k] = est.q
            head_err[k] = abs(np.degrees(hmm.heading_offset() - turn))
        if res.head_world is not None and hand.detected:
            t0 = time.perf_counter()
            q_an[k] = arm_from_depth(res.head_world, hand.p_world, FACING, FLOOR_Z, "right")[0]
            an_ms[k] = (time.perf_counter() - t0) * 1e3
    return DepthGestures(q, labels, q_pf, q_an, ms, an_ms, det, q_hmm, head_err)


def angle_errors_deg(seqs: list[DepthGestures], which: str) -> dict:
    """p50/p95 of |estimate - truth| per angle [deg] over frames where the estimate exists."""
    est = np.vstack([getattr(s, which) for s in seqs])
    true = np.vstack([s.q_true for s in seqs])
    ok = np.all(np.isfinite(est), axis=1)
    e = np.degrees(np.abs(est[ok] - true[ok]))
    names = ("q1", "q2", "q3", "q4")
    return {"coverage": round(float(ok.mean()), 4),
            **{n: {"p50": round(float(np.median(e[:, i])), 1),
                   "p95": round(float(np.percentile(e[:, i], 95)), 1)} for i, n in enumerate(names)}}


def _one(args) -> DepthGestures:
    operator, n_gestures, steering, turn = args
    return depth_gesture_sequence(operator, n_gestures, steering_frames=steering, turn_deg=turn)


def depth_gesture_set(operators, n_gestures: int = 4, steering_frames: int = 0,
                      progress: bool = True, turn_deg: float = 0.0) -> list[DepthGestures]:
    """Several operators' rendered sequences, on every core (rendering is the slow part).

    The workers are spawned: a script calling this must guard its top level with
    `if __name__ == "__main__":` (each worker imports the main module).
    """
    import os
    import sys
    from multiprocessing import get_context

    from tqdm import tqdm

    jobs = [(o, n_gestures, steering_frames, turn_deg) for o in operators]
    n_proc = max(1, min(len(jobs), os.cpu_count() or 1))
    bar = tqdm(total=len(jobs), desc="render + track arm gestures", unit="operator",
               file=sys.stderr, disable=not progress)
    out = []
    if n_proc == 1:
        for j in jobs:
            out.append(_one(j))
            bar.update()
    else:
        with get_context("spawn").Pool(n_proc) as pool:
            for r in pool.imap(_one, jobs):
                out.append(r)
                bar.update()
    bar.close()
    return out


def filled(q: np.ndarray, rest: np.ndarray = REST) -> np.ndarray:
    """Angles with the frames that have none (no head seen) holding the previous ones."""
    q = np.array(q, dtype=float)
    for k in range(len(q)):
        if not np.all(np.isfinite(q[k])):
            q[k] = q[k - 1] if k else rest
    return q
