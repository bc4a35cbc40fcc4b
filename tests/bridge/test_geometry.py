"""Rotations and quaternions of `bridge.geometry` against SciPy and Pinocchio."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from bridge.geometry import matrix_from_quat_xyzw, quat_xyzw_from_matrix, rot_x, rot_y, rot_z


def test_quaternions_are_scipys_to_the_last_bit_and_the_matrices_pinocchios():
    rots = Rotation.random(2000, random_state=3)
    for R, q in zip(rots.as_matrix(), rots.as_quat()):
        want = Rotation.from_matrix(R).as_quat()
        np.testing.assert_array_equal(quat_xyzw_from_matrix(R), want)
        np.testing.assert_allclose(matrix_from_quat_xyzw(q), R, atol=1e-14)
        x, y, z, w = q
        np.testing.assert_allclose(matrix_from_quat_xyzw(2.5 * q),
                                   pin.Quaternion(w, x, y, z).normalized().toRotationMatrix(), atol=1e-14)


def test_axis_rotations_are_scipys():
    for a in np.linspace(-3, 3, 13):
        for axis, f in (("x", rot_x), ("y", rot_y), ("z", rot_z)):
            np.testing.assert_allclose(f(a), Rotation.from_euler(axis, a).as_matrix(), atol=1e-15)
