"""The hand kernel's shape tests and the tracker's noise estimate, against constructed truth."""

from __future__ import annotations

import numpy as np
import pytest

from perception.hands import HandTracker
from perception.kernels import hand as hk
from perception.synthetic.noise import TofNoise
from perception.synthetic.poses import sample_front
from perception.synthetic.scene import SceneConfig, SceneRenderer
from perception.training.crops import operator


def _profile(along, nb=28):
    """The kernel's width profile of points of equal area: area per 1-cm bin from the tip."""
    b = np.clip(((along - along.min()) / 0.01).astype(int), 0, nb - 1)
    return np.bincount(b, minlength=nb).astype(float) * 1e-4


def _strip(rng, length, width, centre, depth_sigma, n=300):
    """Points of a flat strip facing the camera (camera frame: z forward), long along
    image y, with Gaussian depth noise."""
    return np.column_stack([rng.uniform(-width / 2, width / 2, n), rng.uniform(0, length, n),
                            rng.normal(0, depth_sigma, n)]) + centre


def _elongated_3d(p):
    ev = np.linalg.eigvalsh(np.cov(p.T, bias=True))
    return ev[2] >= 1.56 * ev[1]


def _across(p):
    return hk._elongated_across_ray(p.mean(axis=0), np.cov(p.T, bias=True))


def test_an_arm_widened_by_depth_noise_is_elongated_across_the_ray_and_a_patch_is_not():
    rng = np.random.default_rng(0)
    # a fist and some forearm at 2.2 m with 40 mm of depth noise on its nodes: the noise
    # makes the geodesic reach (0.28 m) zigzag, so it spans ~0.14 x 0.07 m; in 3-D the
    # noise is its second axis, across the ray it is a limb
    arm = _strip(rng, 0.14, 0.07, np.array([0.3, -0.1, 2.2]), 0.04)
    assert not _elongated_3d(arm) and _across(arm)
    # a torso corner (0.2 x 0.2 m) is no limb in either view
    patch = _strip(rng, 0.20, 0.20, np.array([0.0, 0.0, 2.2]), 0.04)
    assert not _elongated_3d(patch) and not _across(patch)
    # without the noise the arm is a limb in 3-D already
    clean = _strip(rng, 0.14, 0.07, np.array([0.3, -0.1, 2.2]), 0.0)
    assert _elongated_3d(clean)


@pytest.mark.parametrize("gap_cm, expect", [(5, True), (0, False)])
def test_a_speck_before_the_fingers_is_cut_off_the_width_profile(gap_cm, expect):
    # two flying pixels at the tip, then `gap_cm` of nothing, then a hand and forearm
    rng = np.random.default_rng(2)
    speck = np.array([0.001, 0.004])
    body = 0.005 + gap_cm / 100 + rng.uniform(0, 0.22, 400)
    along = np.concatenate([speck, body])
    start = hk._after_leading_gap(_profile(along))
    if expect:  # the profile starts within a centimetre of the hand's front
        assert abs(start * 0.01 - (0.005 + gap_cm / 100)) <= 0.011
    else:
        assert start == 0


def test_a_gap_past_the_first_third_of_the_area_is_kept():
    # a gap after most of the hand (between the fist and the forearm, seen edge-on) is the
    # hand's own: the profile keeps its start
    along = np.concatenate([np.linspace(0, 0.10, 300), np.linspace(0.13, 0.25, 100)])
    start = hk._after_leading_gap(_profile(along))
    assert start == 0


@pytest.mark.parametrize("noise_mm", [0.0, 5.0, 10.0])
def test_the_tracker_measures_the_rendered_depth_noise(noise_mm):
    rng = np.random.default_rng(3)
    tracker = HandTracker()
    est = []
    for i in range(3):
        op = operator(3000 + i)
        s = sample_front(rng, "224x171", op)
        rf = SceneRenderer(s.camera, SceneConfig(noise=TofNoise.at_mm(noise_mm))).render(
            op, s.pose, rng=rng)
        tracker.update(rf.frame)
        est.append(tracker.noise_1m)
    if noise_mm == 0:
        assert max(est) < 0.0005
    else:  # the model's sigma at 1 m, within 25 %
        assert np.all(np.abs(np.array(est) - noise_mm / 1e3) < 0.25 * noise_mm / 1e3), est
