"""Poses the front-view tracker got wrong, each checked against the renderer's truth.

The poses come from misses of `gesturearm eval perception`'s random operators;
with the tracker before these fixes each one put a hand on a forearm or the
chest, 24-31 cm from the truth.
"""

from __future__ import annotations

import numpy as np
import pytest

from perception.hands import HandTracker
from perception.synthetic.human import Anthropometry, ArmPose, BodyPose, Operator
from perception.synthetic.noise import TofNoise
from perception.synthetic.scene import Camera, SceneConfig, SceneRenderer


def _scene(body, xy, heading_deg, yaw_deg, left, right, seed=0, resolution="224x171",
           noise_m=0.005):
    """(rendered frame, operator, pose) of one front view (224x171, 5 mm noise at 1 m)."""
    d = np.radians
    op = Operator(Anthropometry(*body))
    pose = BodyPose(np.array([xy[0], xy[1], -0.75]), d(heading_deg), d(yaw_deg),
                    ArmPose(d(left[0]), d(left[1]), left[2]),
                    ArmPose(d(right[0]), d(right[1]), right[2]))
    cam = Camera.front(resolution, operator_x=xy[0], height=1.3, look_at_z=1.15)
    rf = SceneRenderer(cam, SceneConfig(noise=TofNoise(sigma_1m=noise_m))).render(
        op, pose, rng=np.random.default_rng(seed))
    return rf, op, pose


def _head_centre(op, pose):
    prims, _, labels = op.primitives(pose)
    return next(p.c for p, lab in zip(prims, labels) if lab == "head")


def _errors(rf, res):
    """Per true hand, the distance [m] to the nearest reported hand; and the reported hands
    more than 10 cm from both true ones."""
    found = [h.p_world for h in res.hands.values() if h.detected]
    err = {s: min((float(np.linalg.norm(p - gt.centre)) for p in found), default=np.inf)
           for s, gt in rf.hands.items()}
    false = [p for p in found if min(np.linalg.norm(p - gt.centre) for gt in rf.hands.values()) > 0.10]
    return err, false


def test_a_fist_raised_beside_the_head_is_not_taken_for_the_head():
    # left arm up beside the head, fist above it: the head's top used to be the fist's,
    # and the head point on the forearm put the other hand on the chest
    rf, op, pose = _scene((1.629, 1.007, 1.02, 1.062), (2.444, -0.02), 149.2, -5.3,
                          ([108, 33, -23, 93], -87, "fist"), ([74, 5, -13, 70], 76, "fist"))
    res = HandTracker().update(rf.frame)
    # the head point is on the face: about one head radius (0.062 H = 10 cm) from its centre
    assert np.linalg.norm(res.head_world - _head_centre(op, pose)) < 0.15
    err, false = _errors(rf, res)
    assert rf.in_view("left") and err["left"] < 0.05 and not false


@pytest.mark.parametrize("seed", [0, 1])
def test_a_forearm_cut_off_by_the_upper_arm_pointing_at_the_camera_ends_in_its_hand(seed):
    # right upper arm toward the camera, forearm up: the depth jump along the upper arm
    # cuts the forearm off the body, and its nearest point is the elbow
    rf, _, _ = _scene((1.629, 1.007, 1.02, 1.062), (2.319, -0.057), 199.6, 5.9,
                      ([50, 44, -16, 67], 10, "fist"), ([92, 23, 18, 93], 87, "palm"), seed)
    err, false = _errors(rf, HandTracker().update(rf.frame))
    assert rf.in_view("right") and err["right"] < 0.05 and not false


def test_an_arm_whose_fist_the_border_cuts_gives_no_hand_on_its_forearm():
    rf, _, _ = _scene((1.932, 0.968, 1.032, 0.937), (2.598, -0.092), 220.6, 10.9,
                      ([42, 9, 21, 11], -25, "palm"), ([127, 50, 20, 92], 201, "fist"))
    # tip, wrist and centre lie inside the image, but part of the fist crosses the border
    assert rf.in_view("right", whole=False) and not rf.in_view("right")
    k = rf.frame.intrinsics
    idx = rf.part_index
    ids = [i for i, lab in enumerate(rf.labels) if lab == "hand_right"]
    rim = np.isin(idx, ids) & ~np.pad(np.ones((k.height - 6, k.width - 6), bool), 3)
    assert rim.any()
    err, false = _errors(rf, HandTracker().update(rf.frame))
    assert err["left"] < 0.05 and not false


@pytest.mark.parametrize("body, xy, heading, yaw, left, right, side", [
    # a hand hanging behind the other, bent forearm: the depth jump at that forearm cuts
    # the hanging arm off the body, at the body's own depth
    ((1.692, 1.005, 1.049, 0.992), (1.517, 0.050), 135.4, 3.7,
     ([36.9, 5.3, -2.0, 76.8], -210.9, "palm"), ([16.4, 15.2, 1.2, 6.9], 10.5, "palm"), "right"),
    ((1.706, 1.019, 1.000, 1.162), (1.911, -0.138), 217.8, 9.6,
     ([69.1, 15.3, 10.1, 64.8], 32.8, "palm"), ([60.6, 18.9, -24.0, 85.1], 163.7, "palm"), "left"),
])
def test_an_arm_cut_off_the_body_at_its_own_depth_is_looked_at(body, xy, heading, yaw, left,
                                                                right, side):
    """An arm behind the other arm is cut off the body graph by the depth jump along that
    arm but lies at the body's depth, so neither the geodesic search nor the one for parts
    held out before the body saw it (poses of two misses of a 1000-frame probe). Its far
    end is now a candidate, at the true hand, and the body's end where the cut fell (the
    arm's stub) is dropped; with some noise draws another end of the body is still chosen
    over it (it is chosen in 4 and 7 of 8 draws)."""
    for seed in range(4):
        rf, _, _ = _scene(body, xy, heading, yaw, left, right, seed)
        tracker = HandTracker()
        tracker.update(rf.frame)
        T = np.linalg.inv(rf.frame.T_world_camera)
        truth = T[:3, :3] @ rf.hands[side].centre + T[:3, 3]
        cut_off = [d[2] for d in tracker.debug if d[0] == "cut_off_hand"]
        assert rf.in_view(side) and cut_off, seed
        assert min(np.linalg.norm(p - truth) for p in cut_off) < 0.06, seed


@pytest.mark.parametrize("body, xy, heading, yaw, left, right", [
    ((1.670, 1.006, 1.080, 0.964), (2.560, -0.015), 165.1, -10.2,
     ([57.0, 0.7, 25.8, 101.1], -85.9, "fist"), ([111.5, 11.8, 31.5, 88.7], 22.5, "fist")),
    ((1.551, 1.023, 0.929, 1.081), (2.355, 0.092), 154.9, -7.0,
     ([-10.9, 10.9, 4.2, 94.0], 118.8, "fist"), ([118.1, 68.6, 4.3, 12.0], 31.8, "fist")),
])
def test_a_far_raised_fist_in_strong_noise_is_cut_at_its_wrist(body, xy, heading, yaw, left, right):
    """2.4-2.6 m away at 10 mm noise (53-68 mm there): the raw range noise smeared the hand's
    points along the ray and its width profile with them, and the wrist was found behind
    the fist, its centroid 9-16 cm from the truth in 2 and 4 of these 8 draws (poses of
    two misses of a 600-frame probe at 320x240). The profile is now read on the filtered
    depth. (In one draw another part is chosen: a miss of the choice, not of the cut.)"""
    errs = []
    for seed in range(8):
        rf, _, _ = _scene(body, xy, heading, yaw, left, right, seed, "320x240", 0.010)
        err, _ = _errors(rf, HandTracker().update(rf.frame))
        assert rf.in_view("right")
        errs.append(err["right"])
    errs = np.array(errs)
    found = errs[errs < 0.30]
    assert len(found) >= 7 and found.max() < 0.07, np.round(errs, 3)
