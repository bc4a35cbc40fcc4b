"""Real Kinect skeletons (MSRC-12, UTKinect) recognised across persons never seen."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import SHARED_DATA

MSRC = SHARED_DATA / "msrc12"
UTK = SHARED_DATA / "utkinect"


@pytest.mark.skipif(not MSRC.is_dir(), reason="shared MSRC-12 recordings not present")
def test_msrc12_gestures_are_recognised_for_persons_never_seen():
    from perception.skeleton.recordings import read_msrc12
    from perception.skeleton.segments import cross_person

    segs = read_msrc12(MSRC)
    assert {s.label for s in segs} == {"lift_arms", "push_right", "shoot", "had_enough"}
    assert len({s.person for s in segs}) == 12 and len(segs) > 400
    r = cross_person(segs, {"09", "10", "11", "12"})
    assert r["accuracy"] >= 0.9


@pytest.mark.skipif(not UTK.is_dir(), reason="shared UTKinect recordings not present")
def test_utkinect_arm_actions_across_persons():
    from perception.skeleton.recordings import read_utkinect
    from perception.skeleton.segments import cross_person

    segs = [s for s in read_utkinect(UTK) if s.label in ("waveHands", "push", "pull", "clapHands")]
    r = cross_person(segs, {"s08", "s09", "s10"})
    assert r["accuracy"] >= 0.8


def test_body_features_measure_displacement_lean_and_knees():
    from perception.skeleton.recordings import J, body_features

    f = np.zeros((20, 3))  # Kinect frame: y up; the person faces -z (toward the camera)
    pts = {"hip_center": (0, 1.0, 0), "shoulder_center": (0, 1.5, 0), "head": (0, 1.7, 0),
           "shoulder_left": (0.2, 1.45, 0), "shoulder_right": (-0.2, 1.45, 0),
           "hip_left": (0.1, 1.0, 0), "hip_right": (-0.1, 1.0, 0),
           "knee_left": (0.1, 0.55, 0), "knee_right": (-0.1, 0.55, 0),
           "ankle_left": (0.1, 0.1, 0), "ankle_right": (-0.1, 0.1, 0)}
    for name, p in pts.items():
        f[J[name]] = p
    seq = np.repeat(f[None], 3, 0)
    seq[2] += np.array([0.4, 0.0, 0.0])  # a step of one shoulder width sideways
    b = body_features(seq)
    # toward shoulder_left: one width along the torso's left axis (x forward, y left, z up)
    np.testing.assert_allclose(b[2, :3], [0.0, 1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(b[:, 3], 0.0, atol=1e-9)  # upright
    np.testing.assert_allclose(b[:, 4], 0.7 / 0.4)  # head 0.7 m above the hips
    np.testing.assert_allclose(b[:, 5:], np.pi)  # straight knees


@pytest.mark.skipif(not UTK.is_dir(), reason="shared UTKinect recordings not present")
def test_utkinect_whole_body_actions_pick_body_features_and_are_recognised():
    from perception.skeleton.recordings import read_utkinect
    from perception.skeleton.segments import cross_person

    segs = read_utkinect(UTK)
    assert len({s.label for s in segs}) == 10
    r = cross_person(segs, {"s08", "s09", "s10"})
    assert r["features"]["features"] == "arm+body" and r["accuracy"] >= 0.85, r
