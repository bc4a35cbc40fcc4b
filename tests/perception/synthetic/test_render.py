"""The synthetic ToF camera against geometry: ray casting, intrinsics, noise, frames."""

from __future__ import annotations

import numpy as np
import pytest

from perception.errors import PerceptionError
from perception.sources.frame import DepthFrame, Intrinsics, look_at
from perception.synthetic.noise import TofNoise, apply_noise
from perception.synthetic.raycast import Box, Capsule, Sphere, render

K = Intrinsics.from_fov(224, 171, 62.0, 45.0)


def test_sphere_depth_matches_the_analytic_intersection_at_every_pixel():
    c, r = np.array([0.1, -0.05, 1.5]), 0.2
    depth, cos_i, index = render([Sphere(c, r)], K)
    rays = K.rays()
    d = rays / np.linalg.norm(rays, axis=-1, keepdims=True)
    b = d @ c
    disc = b ** 2 - (c @ c - r ** 2)
    hit = disc > 1e-6
    t = b - np.sqrt(np.where(hit, disc, 0))
    z_true = t * d[..., 2]
    inside = hit & (index == 0)
    assert inside.sum() > 500
    np.testing.assert_allclose(depth[inside], z_true[inside], atol=1e-5)
    assert np.all(depth[~hit] == 0)
    # the centre pixel looks straight at the sphere: incidence ~ 0
    u, v = K.project(c)
    assert cos_i[int(round(v)), int(round(u))] > 0.99


def test_nearest_primitive_wins_and_capsule_and_box_faces_are_flat_where_they_should_be():
    box = Box(np.array([0.0, 0.0, 2.0]), np.eye(3), np.array([0.5, 0.4, 0.1]))
    cap = Capsule(np.array([-0.3, 0.0, 1.2]), np.array([0.3, 0.0, 1.2]), 0.05)
    depth, _, index = render([box, cap], K)
    front = index == 0
    np.testing.assert_allclose(depth[front], 1.9, atol=1e-5)  # the box's front face z = 1.9
    axis_row = int(round(K.cy))
    on_axis = index[axis_row] == 1
    assert on_axis.sum() > 20
    np.testing.assert_allclose(depth[axis_row][on_axis].min(), 1.15, atol=2e-3)  # 1.2 - r


def test_back_projection_inverts_projection():
    depth = np.full((K.height, K.width), 2.0, np.float32)
    frame = DepthFrame(depth, K, look_at([0, 0, 1.3], [2, 0, 1.3]))
    pts = frame.points_camera()
    uv = K.project(pts)
    v, u = np.nonzero(frame.valid)
    np.testing.assert_allclose(uv[:, 0], u, atol=1e-9)
    np.testing.assert_allclose(uv[:, 1], v, atol=1e-9)
    world = frame.to_world(pts[:1])
    assert world[0, 0] == pytest.approx(2.0, abs=1e-9)  # camera looks along world +x
    np.testing.assert_allclose(frame.up_camera, [0, -1, 0], atol=1e-12)  # world up = image up


def test_tof_noise_grows_with_distance_squared():
    rng = np.random.default_rng(0)
    sig = []
    for z in (1.0, 2.0):
        clean = np.full((200, 200), z, np.float32)
        noisy = apply_noise(clean, np.ones_like(clean), TofNoise(0.005, 0.0, 0.08, 0.0, 0.0), rng)
        sig.append(float(np.std(noisy - clean)))
    assert sig[0] == pytest.approx(0.005, rel=0.05)
    assert sig[1] / sig[0] == pytest.approx(4.0, rel=0.08)


def test_flying_pixels_lie_between_the_surfaces_and_dropouts_read_zero():
    rng = np.random.default_rng(1)
    clean = np.full((100, 100), 2.0, np.float32)
    clean[:, :50] = 1.0
    noisy = apply_noise(clean, np.ones_like(clean), TofNoise(0.0, 1.0, 0.08, 0.01, 0.0), rng)
    edge = noisy[:, 49]
    assert np.all((edge == 0) | ((edge >= 1.0) & (edge <= 2.0)))
    assert np.mean(np.abs(edge[edge > 0] - 1.0) > 1e-6) > 0.8  # most edge pixels fly
    assert 0.003 < np.mean(noisy == 0) < 0.03


@pytest.mark.parametrize("bad, match", [
    (np.zeros((171, 224), np.uint16), "float metres"),
    (np.zeros((10, 10), np.float32), "intrinsics"),
    (np.zeros((2, 171, 224), np.float32), "2-D"),
])
def test_bad_frames_are_refused_with_the_problem_named(bad, match):
    with pytest.raises(PerceptionError, match=match):
        DepthFrame(bad, K, source="x.png")


def test_incidence_on_a_tilted_box_face_matches_the_face_normal_at_every_pixel():
    """cos_i = n . (-ray) / |ray| on the face seen, n the face's normal (a non-square
    screen box: an earlier reshape scrambled box normals across rows and columns)."""
    R = look_at([0, 0, 0], [0.3, 0.2, 1.0])[:3, :3]  # box axes: a tilted frame
    box = Box(np.array([0.05, -0.02, 1.6]), R, np.array([0.4, 0.25, 0.002]))  # a plate
    _, cos_i, index = render([box], K)
    rays = K.rays()
    seen = index == 0
    for axis in (0, 1):  # off the rim, where the plate's edges are seen
        seen &= np.roll(seen, 2, axis) & np.roll(seen, -2, axis)
    assert seen.sum() > 2000
    d = rays[seen] / np.linalg.norm(rays[seen], axis=1, keepdims=True)
    # the camera at the origin sees the face whose outward normal points back to it
    normals = np.concatenate([R.T, -R.T])
    facing = normals @ (-box.c)
    n = normals[np.argmax(facing)]
    np.testing.assert_allclose(cos_i[seen], -(d @ n), atol=1e-5)


def test_the_amplitude_noise_is_the_depth_noise_seen_as_phase_noise():
    """A ToF camera's range noise is c / (4 pi f_mod) times its phase noise, which is the
    amplitude's relative noise: at 20 MHz the two noises' ratio is 1.19 m at every range."""
    from perception.synthetic.noise import TofNoise, apply_amplitude_noise, apply_noise

    rng = np.random.default_rng(3)
    noise = TofNoise(sigma_1m=0.005, flying_fraction=0.0, dropout=0.0, min_cos_incidence=0.0)
    for z in (1.0, 2.5):
        depth = np.full((200, 200), z, np.float32)
        amp = np.full_like(depth, 0.7 / z ** 2)
        noisy = apply_noise(depth, np.ones_like(depth), noise, rng)
        a = apply_amplitude_noise(amp, depth, noisy, noise, rng)
        ratio = np.std(noisy - depth) / np.std(a / amp - 1.0)
        assert ratio == pytest.approx(299_792_458 / (4 * np.pi * 20e6), rel=0.03)
    noisy[:10] = 0  # no depth reading, no amplitude
    assert not np.any(apply_amplitude_noise(amp, depth, noisy, noise, rng)[:10])
