"""A frame's camera <-> world transforms."""

from __future__ import annotations

import numpy as np

from perception.sources.frame import DepthFrame, Intrinsics, look_at


def test_to_camera_is_what_the_inverse_pose_gives_and_undoes_to_world():
    T = look_at(np.array([2.0, -1.0, 1.3]), np.array([0.0, 0.5, 0.2]))
    frame = DepthFrame(np.ones((4, 5), np.float32), Intrinsics(5.0, 5.0, 2.0, 1.5, 5, 4), T)
    p_world = np.random.default_rng(0).normal(size=(7, 3))
    T_cw = np.linalg.inv(T)
    np.testing.assert_allclose(frame.to_camera(p_world), p_world @ T_cw[:3, :3].T + T_cw[:3, 3], atol=1e-12)
    np.testing.assert_allclose(frame.to_world(frame.to_camera(p_world)), p_world, atol=1e-12)
    np.testing.assert_allclose(frame.to_camera(p_world[0]), frame.to_camera(p_world)[0])
